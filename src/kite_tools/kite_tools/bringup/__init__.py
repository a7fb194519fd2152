"""Bring-up of the graph: profiles, processes, executables."""
