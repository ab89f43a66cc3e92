"""A bare rclpy relay hop (the latency floor of bench_latency.py).

``measurements`` hop: GasTurbineMeasurement on gt/measurements -> Residuals on fdi/residuals;
``residuals`` hop: Residuals on fdi/residuals -> FaultIsolation on fdi/fault. Each copies the
sample and header and fills the rest with constants: the ROS cost of one message in and out.

Run as a process: python relay_hop.py measurements|residuals NAMESPACE
"""

from __future__ import annotations

import sys

import rclpy
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement, Residuals
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


def make_relay(hop: str, context=None, namespace: str = "") -> Node:
    node = Node(f"relay_{hop}", context=context, namespace=namespace)
    if hop == "measurements":
        pub = node.create_publisher(Residuals, "fdi/residuals", QOS)

        def cb(m):
            out = Residuals(sample=m.sample, residual=[0.0] * 4, lower=[0.0] * 4,
                            upper=[0.0] * 4, alarm=[False] * 4, ready=True, beta=2.0,
                            mode="free_run")
            out.header = m.header
            pub.publish(out)

        node.create_subscription(GasTurbineMeasurement, "gt/measurements", cb, QOS)
    else:
        pub = node.create_publisher(FaultIsolation, "fdi/fault", QOS)

        def cb(m):
            out = FaultIsolation(sample=m.sample, fault=0, label="none", output=[0.0, 0.0],
                                 distance=0.0, detected=False)
            out.header = m.header
            pub.publish(out)

        node.create_subscription(Residuals, "fdi/residuals", cb, QOS)
    return node


def main() -> None:
    rclpy.init()
    node = make_relay(sys.argv[1], namespace=sys.argv[2])
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
