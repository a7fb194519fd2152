"""The far side of the interface round-trip test, in its own OS process.

For every kite_interfaces message type it echoes PREFIX/<Name>/in to PREFIX/<Name>/out; for
every service type it offers PREFIX/<Name> whose response is filled from a seed taken from the
request's field values (not its CDR bytes: their padding is not defined), so the
caller can tell that both directions carried every field.
"""
import sys

from rclpy.node import Node

from kite_common.main import run_node

sys.path.insert(0, __import__('os').path.dirname(__file__))
from interface_fill import interface_names, load, seeded  # noqa: E402

QOS = 10


class Peer(Node):
    def __init__(self, prefix: str):
        super().__init__('roundtrip_peer')
        msgs, srvs = interface_names()
        self._keep = []
        for name in msgs:
            cls = load('kite_interfaces', 'msg', name)
            pub = self.create_publisher(cls, f'{prefix}/{name}/out', QOS)
            self._keep.append(pub)
            self._keep.append(self.create_subscription(cls, f'{prefix}/{name}/in', pub.publish, QOS))
        for name in srvs:
            cls = load('kite_interfaces', 'srv', name)

            def handle(request, response, cls=cls):
                return seeded(cls.Response, repr(request).encode())
            self._keep.append(self.create_service(cls, f'{prefix}/{name}', handle))
        self.get_logger().info(f'peer ready: {len(msgs)} messages, {len(srvs)} services')


def main():
    return run_node(lambda: Peer(sys.argv[1] if len(sys.argv) > 1 else '/roundtrip'), args=[sys.argv[0]])


if __name__ == '__main__':
    raise SystemExit(main())
