"""Plant parameters: the design point of the ~5 MW single-shaft machine and the constants derived
from it (map scaling, flow capacities, valve area), packed for the C kernel.

Every number is an engineering estimate for a machine of this class; the reasoning is in
docs/plant.md (parameter table).  ``PlantParameters`` holds the *design choices*;
:func:`derive` closes the design-point cycle (mass, energy and shaft balances) to get the
component constants, so the model is exactly in equilibrium at the design valve angle.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from gt_fdi import SAMPLE_TIME

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class PlantParameters:
    """Design choices of the plant (SI units). Derived constants come from :func:`derive`."""

    # ambient, gas properties, fuel
    pamb: float = 101_325.0  # Pa
    tamb: float = 288.15  # K
    cpa: float = 1005.0  # J/(kg K), air
    ga: float = 1.40
    cpg: float = 1150.0  # J/(kg K), combustion gas
    gg: float = 1.333
    lhv: float = 43.0e6  # J/kg, natural gas / light distillate
    eta_b: float = 0.99  # combustion efficiency
    # design point (at the design valve angle av_d)
    speed_rpm: float = 14_000.0
    wc_d: float = 20.0  # kg/s corrected air flow at phi = 1
    pr_d: float = 12.0  # compressor pressure ratio
    tit_d: float = 1300.0  # K turbine inlet temperature
    av_d: float = 1.00  # rad, design valve angle
    k_in: float = 0.010  # inlet duct loss dp/pamb at phi = 1
    dp_cc: float = 0.045  # combustor pressure loss (p2 - p3)/p2
    bleed: float = 0.05  # cooling bleed fraction of compressor flow
    ploss_frac: float = 0.012  # mechanical loss / compressor power at design
    # compressor map (design speed line and efficiency island)
    pr_pk: float = 14.6  # peak pressure ratio of the design speed line
    phi_pk: float = 0.92  # corrected flow at the peak
    d_surge: float = 0.05  # surge line at phi_pk (1 + d_surge): finite slope at surge
    eta_pk: float = 0.87
    phi_eta: float = 0.97
    e_eta: float = 6.0
    k_eta_n: float = 1.0
    # turbine
    eta_td: float = 0.88  # isentropic efficiency at design blade-speed ratio
    k_nu: float = 0.6  # efficiency curvature vs blade-speed ratio
    # valve: A(av) = a_leak + a_valve (1 - cos av)
    leak_frac: float = 0.03  # closed-valve leakage area / design area
    # volumes (residence times ~ 0.05-0.15 s at design, see docs)
    v2: float = 0.40  # m^3 compressor delivery plenum (diffuser, casing, liner annulus)
    v3: float = 0.45  # m^3 combustor flame tube + transition duct
    v4: float = 2.50  # m^3 turbine exit duct up to the butterfly valve
    # shaft
    inertia: float = 5.0  # kg m^2
    # governor (PI on normalised speed error) and fuel actuator
    kp: float = 10.0  # kg/s per unit speed error
    ki: float = 20.0  # kg/s^2 per unit speed error
    wf_min: float = 0.08  # kg/s
    wf_max: float = 0.80  # kg/s (actuator stroke)
    tau_a: float = 0.10  # s
    fs0: float = 0.0  # healthy stiction band, fraction of stroke
    fc0: float = 0.0  # healthy Coulomb band, fraction of stroke
    # sensors
    tau_tc: float = 2.0  # s thermocouple
    tau_p: float = 0.04  # s pressure transducers + sensing lines
    tau_q: float = 0.10  # s torque meter filter
    sig_av: float = 0.002  # rad
    sig_ff: float = 0.002  # kg/s (~0.5 % of the design fuel flow)
    sig_q_rel: float = 0.007  # of design torque
    sig_t: float = 0.7  # K
    sig_p_rel: float = 0.002  # of design pressure
    # nominal fault magnitudes (size = 1.0), calibration in docs/plant.md
    f1_flow: float = 0.025  # compressor flow-capacity loss
    f1_eta: float = 0.0125  # compressor efficiency loss (2:1)
    f2_drift: float = 6.0  # K thermocouple drift
    f3_eta: float = 0.030  # turbine efficiency loss
    f3_leak: float = 0.010  # rotor bypass leak, fraction of turbine flow
    f4_fs: float = 0.020  # added stiction band, fraction of stroke
    f4_fc: float = 0.010  # added Coulomb band, fraction of stroke
    # envelope
    sm_min: float = 0.0
    n_max: float = 1.10
    n_min: float = 0.90
    tit_max: float = 1500.0  # K
    far_min: float = 0.006  # lean blow-out fuel/air ratio
    tit_min_fuel_limit: float = 950.0  # K: fuel at its minimum with TIT below -> flame-out
    # integration
    ts: float = SAMPLE_TIME
    nsub: int = 10
    noise_scale: float = 1.0

    def with_(self, **changes: float) -> PlantParameters:
        """Copy with some fields changed."""
        return replace(self, **changes)


@dataclass(frozen=True)
class DesignPoint:
    """The closed design cycle (what :func:`derive` computed); SI units."""

    values: dict[str, float] = field(default_factory=dict)


def _compressor_eta(p: PlantParameters, phi: float) -> float:
    x = phi / p.phi_eta - 1.0
    return p.eta_pk * (1.0 - p.e_eta * x * x)


def derive(p: PlantParameters) -> tuple[dict[str, float], dict[str, float]]:
    """Close the design-point cycle and return (kernel parameters, design-point values)."""
    ra = p.cpa * (p.ga - 1.0) / p.ga
    rg = p.cpg * (p.gg - 1.0) / p.gg
    omega_d = p.speed_rpm * RPM
    # compressor speed-line curvature so that phi = 1 sits at pr_d on the design speed line
    c_map = (1.0 - p.pr_d / p.pr_pk) / (1.0 / p.phi_pk - 1.0) ** 2
    # inlet and compressor at phi = 1 (the kernel's fixed-point inlet pass converges there)
    p1 = p.pamb * (1.0 - p.k_in)
    p2 = p.pr_d * p1
    wc = p.wc_d * p1 / 101_325.0 * math.sqrt(288.15 / p.tamb)
    eta_c = _compressor_eta(p, 1.0)
    t2 = p.tamb * (1.0 + (p.pr_d ** ((p.ga - 1.0) / p.ga) - 1.0) / eta_c)
    pc = wc * p.cpa * (t2 - p.tamb)
    # bleed, combustor loss
    wb = p.bleed * wc
    k_b = wb * math.sqrt(t2) / p2
    wcc = wc - wb
    p3 = p2 * (1.0 - p.dp_cc)
    rho2 = p2 / (ra * t2)
    zeta_cc = rho2 * (p2 - p3) / wcc**2
    # combustor energy balance: wcc cpa T2 + eta_b wf LHV = (wcc + wf) cpg T3
    t3 = p.tit_d
    wf = wcc * (p.cpg * t3 - p.cpa * t2) / (p.eta_b * p.lhv - p.cpg * t3)
    wt = wcc + wf
    # shaft balance: Pt = Pc + Ploss -> turbine expansion ratio
    ploss = p.ploss_frac * pc
    pt = pc + ploss
    dhs = pt / (wt * p.eta_td)
    tau = 1.0 - dhs / (p.cpg * t3)
    r = tau ** (p.gg / (p.gg - 1.0))
    p4 = r * p3
    k_t = wt / (p3 / math.sqrt(t3) * math.sqrt(1.0 - r * r))
    t4t = t3 - p.eta_td * dhs / p.cpg
    t4 = (wt * p.cpg * t4t + wb * p.cpa * t2) / ((wt + wb) * p.cpg)
    wv = wt + wb
    # valve area at design (choked at the design back pressure if p4/pamb is supercritical)
    g = p.gg
    prc = (2.0 / (g + 1.0)) ** (g / (g - 1.0))
    pr = p.pamb / p4
    if pr <= prc:
        psi = math.sqrt(g * (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0)))
    else:
        psi = math.sqrt(2.0 * g / (g - 1.0) * (pr ** (2.0 / g) - pr ** ((g + 1.0) / g)))
    area_d = wv * math.sqrt(rg * t4) / (p4 * psi)
    a_leak = p.leak_frac * area_d
    a_valve = (area_d - a_leak) / (1.0 - math.cos(p.av_d))
    stroke = p.wf_max
    torque_d = pc / omega_d
    kern = {
        "pamb": p.pamb, "tamb": p.tamb, "cpa": p.cpa, "ga": p.ga, "ra": ra,
        "cpg": p.cpg, "gg": p.gg, "rg": rg, "lhv": p.lhv, "eta_b": p.eta_b,
        "k_in": p.k_in, "omega_d": omega_d, "wc_d": p.wc_d, "pr_pk": p.pr_pk,
        "phi_pk": p.phi_pk, "c_map": c_map, "d_surge": p.d_surge, "eta_pk": p.eta_pk,
        "phi_eta": p.phi_eta, "e_eta": p.e_eta, "k_eta_n": p.k_eta_n,
        "v2": p.v2, "v3": p.v3, "v4": p.v4, "zeta_cc": zeta_cc, "k_b": k_b, "k_t": k_t,
        "eta_td": p.eta_td, "k_nu": p.k_nu, "dh_sd": dhs, "a_valve": a_valve,
        "a_leak": a_leak, "pr_crit": prc,
        "psi_crit": math.sqrt(g * (2.0 / (g + 1.0)) ** ((g + 1.0) / (g - 1.0))),
        "inertia": p.inertia, "ploss_d": ploss, "n_ref": 1.0,
        "kp": p.kp, "ki": p.ki, "wf_min": p.wf_min, "wf_max": p.wf_max, "tau_a": p.tau_a,
        "fs0": p.fs0 * stroke, "fc0": p.fc0 * stroke, "tau_tc": p.tau_tc,
        "tau_p": p.tau_p, "tau_q": p.tau_q,
        "sig_av": p.sig_av * p.noise_scale, "sig_ff": p.sig_ff * p.noise_scale,
        "sig_q": p.sig_q_rel * torque_d * p.noise_scale, "sig_t": p.sig_t * p.noise_scale,
        "sig_pocc": p.sig_p_rel * p3 * p.noise_scale,
        "sig_pccb": p.sig_p_rel * p2 * p.noise_scale,
        "f1_flow": p.f1_flow, "f1_eta": p.f1_eta, "f2_drift": p.f2_drift,
        "f3_eta": p.f3_eta, "f3_leak": p.f3_leak, "f4_fs": p.f4_fs * stroke,
        "f4_fc": p.f4_fc * stroke, "sm_min": p.sm_min, "n_max": p.n_max, "n_min": p.n_min,
        "tit_max": p.tit_max, "far_min": p.far_min,
        "tit_min_fuel_limit": p.tit_min_fuel_limit, "ts": p.ts, "nsub": float(p.nsub),
    }
    design = {
        "omega": omega_d, "p1": p1, "p2": p2, "p3": p3, "p4": p4, "t2": t2, "t3": t3,
        "t4": t4, "t4t": t4t, "wc": wc, "wb": wb, "wcc": wcc, "wf": wf, "wt": wt, "wv": wv,
        "pc": pc, "pt": pt, "ploss": ploss, "eta_c": eta_c, "torque": torque_d,
        "area": area_d, "expansion_ratio": 1.0 / r, "m3": p3 * p.v3 / (rg * t3),
        "tau_v2": p2 * p.v2 / (ra * t2) / wc, "tau_v3": p3 * p.v3 / (rg * t3) / wt,
        "tau_v4": p4 * p.v4 / (rg * t4) / wv,
    }
    return kern, design


DEFAULT = PlantParameters()


def as_dict(p: PlantParameters) -> dict[str, float]:
    """Plain dict of the design choices (for metadata files)."""
    return asdict(p)
