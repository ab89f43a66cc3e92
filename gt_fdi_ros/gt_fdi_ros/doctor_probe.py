"""ROS-side checks of ``gt-fdi doctor``: prints ``OK name: detail`` / ``FAIL name: detail``.

Checks rclpy and its RMW implementation, that every gt_fdi_msgs type imports, and that a
message published by one node reaches another node through DDS (own context, unique topic).
"""

from __future__ import annotations

import importlib.metadata as md
import os
import sys
import time
import uuid


def _say(ok: bool, name: str, detail: str) -> None:
    print(f"{'OK' if ok else 'FAIL'} {name}: {detail}", flush=True)


def main() -> int:
    try:
        import rclpy
        from rclpy.utilities import get_rmw_implementation_identifier
    except Exception as exc:  # report, don't crash
        _say(False, "rclpy import", f"{type(exc).__name__}: {exc}")
        return 1
    _say(True, "rclpy import", f"ros-rclpy {md.version('ros-rclpy')} "
         f"({os.path.dirname(rclpy.__file__)})")
    try:
        from gt_fdi_msgs.msg import FaultIsolation, FaultTruth, GasTurbineMeasurement, Residuals
        _say(True, "gt_fdi_msgs import", "GasTurbineMeasurement, FaultTruth, Residuals, "
             "FaultIsolation")
    except Exception as exc:
        _say(False, "gt_fdi_msgs import", f"{type(exc).__name__}: {exc}")
        return 1
    del FaultIsolation, FaultTruth, Residuals

    ctx = rclpy.Context()
    try:
        rclpy.init(context=ctx, args=[])
        _say(True, "rmw implementation", get_rmw_implementation_identifier())
    except Exception as exc:
        _say(False, "rclpy init", f"{type(exc).__name__}: {exc}")
        return 1
    try:
        from rclpy.executors import SingleThreadedExecutor
        topic = f"doctor_{uuid.uuid4().hex[:8]}/roundtrip"
        pub_node = rclpy.create_node("gt_fdi_doctor_pub", context=ctx)
        sub_node = rclpy.create_node("gt_fdi_doctor_sub", context=ctx)
        got = []
        sub_node.create_subscription(GasTurbineMeasurement, topic, got.append, 10)
        pub = pub_node.create_publisher(GasTurbineMeasurement, topic, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(pub_node)
        ex.add_node(sub_node)
        msg = GasTurbineMeasurement(sample=42, toc=640.5)
        t0 = time.monotonic()
        deadline = t0 + 20.0
        while not got and time.monotonic() < deadline:
            pub.publish(msg)
            ex.spin_once(timeout_sec=0.1)
        ok = bool(got) and got[0].sample == 42 and got[0].toc == 640.5
        detail = (f"GasTurbineMeasurement between two nodes in "
                  f"{(time.monotonic() - t0) * 1e3:.1f} ms "
                  f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')})" if ok
                  else "no message received within 20 s")
        _say(ok, "dds round trip", detail)
        ex.shutdown()
        return 0 if ok else 1
    except Exception as exc:
        _say(False, "dds round trip", f"{type(exc).__name__}: {exc}")
        return 1
    finally:
        rclpy.try_shutdown(context=ctx)


if __name__ == "__main__":
    sys.exit(main())
