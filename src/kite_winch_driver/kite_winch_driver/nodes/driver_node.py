"""The winch driver lifecycle node (minimal: configure, activate, deactivate, cleanup; no backend yet)."""
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn

from kite_common.diagnostics import OK, Diagnostics
from kite_common.main import run_node


class WinchDriver(LifecycleNode):
    def __init__(self):
        super().__init__('winch_driver')
        self.diagnostics = Diagnostics(self, lambda: (OK, 'minimal driver, no backend yet', {}))

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        return super().on_activate(state)

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        return super().on_deactivate(state)

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        return TransitionCallbackReturn.SUCCESS


def main(args=None) -> int:
    return run_node(WinchDriver, args)


if __name__ == '__main__':
    raise SystemExit(main())
