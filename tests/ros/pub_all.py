"""Publish every gt_fdi_msgs sample on ``<ns>/<type>`` until killed (cross-process test)."""

import sys
import time

import rclpy
from msg_samples import samples
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> None:
    ns = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node("pub_all", namespace=ns)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [(node.create_publisher(type(m), type(m).__name__, qos), m) for m in samples()]
    print("ready", flush=True)
    try:
        while rclpy.ok():
            for p, m in pubs:
                p.publish(m)
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
