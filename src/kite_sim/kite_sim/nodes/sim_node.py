"""The sim node (minimal: comes up, reports on /diagnostics, exits cleanly)."""
from kite_common.main import run_node
from kite_common.minimal import MinimalNode


def main(args=None) -> int:
    return run_node(lambda: MinimalNode('sim', 'minimal node, capability not built yet'), args)


if __name__ == '__main__':
    raise SystemExit(main())
