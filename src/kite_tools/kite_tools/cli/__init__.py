"""The `kite` command line: run nodes, bring up the graph, batch simulation, bags."""
