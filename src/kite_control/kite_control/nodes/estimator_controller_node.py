"""The estimator and the controller in one process, on one executor: /winch/state goes from one to the
other inside the process (Fast DDS's intra-process delivery), one inter-process hop less on the
sensor -> command path (docs/perf/controller.md, thirteenth round: measured, not chosen for the profiles).

The price is fault containment: a crash of either takes both down (the driver then goes neutral on the
stale command, as for a controller crash). Parameters given with -p reach both nodes; a params file
takes a section per node name (`estimator:` and `controller:`)."""
from __future__ import annotations

from kite_common.main import run_nodes
from kite_control.nodes.controller_node import ControllerNode
from kite_control.nodes.estimator_node import EstimatorNode


def main(args=None) -> int:
    return run_nodes([EstimatorNode, ControllerNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
