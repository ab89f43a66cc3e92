"""One filled-in message of every gt_fdi_msgs type, and a field-by-field comparison."""

from __future__ import annotations


def samples():
    from gt_fdi_msgs.msg import FaultIsolation, FaultTruth, GasTurbineMeasurement, Residuals

    m = GasTurbineMeasurement(sample=1234, av=0.61, ff=0.3125, qoc=3456.5, toc=641.25,
                              pocc=1.17e6, pccb=1.21e6)
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 98, 760000000, "gt7"
    t = FaultTruth(sample=1234, fault=FaultTruth.TURBINE_SEAL_DAMAGE,
                   label="turbine_seal_damage", size=1.0, severity=0.25, inception=250, ramp=500)
    r = Residuals(sample=1234, residual=[0.5, -0.25, 10.0, -20.0], lower=[-1.0, -2.0, -30.0, -40.0],
                  upper=[1.0, 2.0, 30.0, 40.0], alarm=[False, True, False, True],
                  fault_detected=True, ready=True, beta=2.0, mode="free_run",
                  ff_residual=0.0042, ff_lower=-0.0035, ff_upper=0.0036, ff_alarm=True,
                  ff_ready=True, toc_parity_residual=-0.41, toc_parity_ready=True)
    f = FaultIsolation(sample=1234, fault=FaultIsolation.FUEL_ACTUATOR_FRICTION,
                       label="fuel_actuator_friction", output=[0.97, 0.02], distance=0.035,
                       detected=True)
    return [m, t, r, f]


def same(a, b) -> bool:
    """Equal field by field (arrays compared as lists)."""
    for name in a.get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if hasattr(x, "get_fields_and_field_types"):
            if not same(x, y):
                return False
        elif list(x) != list(y) if hasattr(x, "__len__") and not isinstance(x, str) else x != y:
            return False
    return True
