/*
 * gt_fdi plant kernel: lumped inter-component-volume model of a single-shaft industrial gas
 * turbine (compressor, compressor delivery plenum, combustor, compressor turbine, exit duct,
 * butterfly back-pressure valve, cooling bleed, shaft, PI speed governor, fuel actuator with
 * friction, sensors).  Plain C99, no Python C API: loaded with ctypes by kernel.py.
 *
 * Units: SI throughout (Pa, K, kg/s, W, rad/s, rad, N m).  The equations are documented in
 * docs/plant.md; each function below is one component.
 *
 * Time base: sample k is the state at t_k = k*Ts.  The valve angle av[k] and the fault
 * severities of sample k are held over [t_k, t_k+Ts), which is integrated with nsub fixed RK4
 * substeps.  The governor and the fuel actuator are updated at the end of every substep (a
 * digital governor running at the substep rate, one substep of computational delay).
 *
 * The layout of GtParams must match kernel.py (_PARAM_FIELDS) field by field.
 */
#include <math.h>
#include <string.h>

typedef struct {
    /* ambient and gas properties */
    double pamb, tamb;            /* ambient pressure [Pa], temperature [K] */
    double cpa, ga, ra;           /* air: cp [J/kg/K], gamma [-], R [J/kg/K] */
    double cpg, gg, rg;           /* combustion gas: cp, gamma, R */
    double lhv, eta_b;            /* fuel lower heating value [J/kg], combustion efficiency */
    /* inlet duct */
    double k_in;                  /* inlet total-pressure loss at design corrected flow [-] */
    /* compressor map */
    double omega_d;               /* design speed [rad/s] */
    double wc_d;                  /* reference corrected flow (phi = 1) [kg/s] */
    double pr_pk;                 /* peak pressure ratio of the design speed line */
    double phi_pk;                /* corrected flow at the peak of the design speed line */
    double c_map;                 /* curvature of the speed line */
    double d_surge;               /* surge line lies at phi = phi_pk (1 + d_surge) */
    double eta_pk, phi_eta, e_eta, k_eta_n; /* efficiency island */
    /* volumes */
    double v2, v3, v4;            /* delivery plenum, combustor, exit duct [m^3] */
    /* combustor pressure loss, bleed, turbine, valve */
    double zeta_cc;               /* dp = zeta w^2 / rho [1/m^4] */
    double k_b;                   /* bleed: wb = k_b p2 / sqrt(T2) */
    double k_t;                   /* turbine flow capacity (Stodola) */
    double eta_td, k_nu, dh_sd;   /* turbine efficiency vs blade-speed ratio */
    double a_valve, a_leak;       /* valve: A = a_leak + a_valve (1 - cos av) [m^2] */
    double pr_crit, psi_crit;     /* valve: critical pressure ratio, choked flow function */
    /* shaft */
    double inertia;               /* [kg m^2] */
    double ploss_d;               /* mechanical loss at design speed [W] */
    /* governor and actuator */
    double n_ref, kp, ki;         /* speed set point [-]; PI gains [kg/s], [kg/s^2] */
    double wf_min, wf_max;        /* fuel limits = actuator stroke [kg/s] */
    double tau_a;                 /* actuator time constant [s] */
    double fs0, fc0;              /* healthy stiction / Coulomb band [kg/s] */
    /* sensors */
    double tau_tc, tau_p, tau_q;  /* thermocouple, pressure, torque lags [s] */
    double sig_av, sig_ff, sig_q, sig_t, sig_pocc, sig_pccb; /* noise std (abs units) */
    /* nominal (full, size = 1) fault magnitudes */
    double f1_flow, f1_eta;       /* compressor flow capacity / efficiency loss [-] */
    double f2_drift;              /* thermocouple drift [K] */
    double f3_eta, f3_leak;       /* turbine efficiency loss, rotor bypass leak [-] */
    double f4_fs, f4_fc;          /* added stiction / Coulomb band [kg/s] */
    /* envelope limits */
    double sm_min, n_max, n_min, tit_max, far_min, tit_min_fuel_limit;
    /* integration */
    double ts;                    /* sample time [s] */
    double nsub;                  /* substeps per sample */
} GtParams;

/* state vector */
enum { X_OMEGA, X_P2, X_P3, X_M3, X_P4, X_XI, X_WF, X_STUCK, X_TC, X_SP3, X_SP2, X_SQ, NX };
#define NDYN 5 /* omega, p2, p3, m3, p4 are integrated by RK4 */

/* output row */
enum {
    O_AV_M, O_FF_M, O_QOC_M, O_TOC_M, O_POCC_M, O_PCCB_M,
    O_AV, O_OMEGA, O_N, O_WC, O_WB, O_WCC, O_WT, O_WV, O_WF, O_WF_DEM,
    O_T1, O_T2, O_T3, O_T4, O_P1, O_P2, O_P3, O_P4,
    O_PC, O_PT, O_PLOSS, O_Q, O_DOMEGA, O_QC, O_SM, O_ETA_C, O_ETA_T, O_PHI,
    O_TOC_SENSOR, O_DRIFT, O_T4T, O_WLEAK, O_AREA, O_XI, O_M3, O_STUCK, NOUT
};

/* envelope violation codes */
enum {
    E_OK, E_SURGE, E_OVERSPEED, E_UNDERSPEED, E_TIT_HIGH, E_FLAMEOUT, E_NEG_FLOW, E_NAN,
    E_FUEL_LIMIT, E_PRESSURE
};

/* fault-dependent parameters of one interval */
typedef struct {
    double flow_f, eta_c_f;  /* f1: compressor flow capacity and efficiency factors */
    double drift;            /* f2: thermocouple drift [K] */
    double eta_t_f, leak;    /* f3: turbine efficiency factor, rotor bypass fraction */
    double fs, fc;           /* f4: stiction and Coulomb bands [kg/s] */
} Faults;

/* algebraic variables of one evaluation */
typedef struct {
    double n, p1, t2, phi, wc, eta_c, sm, pc, wb, t3, wcc, wt, wleak, eta_t, pt, t4t, t4, wv,
        ploss, q, domega;
} Aux;

/* ---------------------------------------------------------------- components ----------- */

/* Compressor map: corrected flow phi (fraction of wc_d) on the speed line n at pressure
 * ratio pr.  Speed line PR = PRpk(n) (1 - c (phi/phi_pk(n) - 1)^2), taken on its stable
 * (negative-slope) branch; beyond the peak the flow is held at the peak (surge flagged by
 * the surge margin). */
static double compressor_phi(const GtParams *p, double n, double pr)
{
    double prpk = 1.0 + (p->pr_pk - 1.0) * n * n;  /* peak PR grows ~ n^2 (Euler work) */
    double phipk = p->phi_pk * n;                   /* peak flow ~ n */
    double arg = (1.0 - pr / prpk) / p->c_map;
    if (arg < 0.0) arg = 0.0;
    return phipk * (1.0 + sqrt(arg));
}

/* Inlet duct + compressor: flow [kg/s], delivery temperature [K], power [W], surge margin. */
static void compressor(const GtParams *p, const Faults *f, double omega, double p2, Aux *a)
{
    double n = omega / p->omega_d;
    double nc = n / sqrt(p->tamb / 288.15);          /* corrected speed */
    /* inlet duct loss dp = k_in phi^2 pamb, one fixed-point pass from the design loss */
    double phi0 = compressor_phi(p, nc, p2 / (p->pamb * (1.0 - p->k_in)));
    double p1 = p->pamb * (1.0 - p->k_in * phi0 * phi0);
    double pr = p2 / p1;
    double phi_u = compressor_phi(p, nc, pr);        /* clean-map corrected flow */
    double phi = phi_u * f->flow_f;                  /* f1: fouled flow capacity */
    /* surge margin at constant corrected speed: PR_surge / PR - 1 */
    double prpk = 1.0 + (p->pr_pk - 1.0) * nc * nc;
    double pr_surge = prpk * (1.0 - p->c_map * p->d_surge * p->d_surge);
    /* f1: fouling lowers the surge line (pressure rise capability ~ flow capacity^2) */
    pr_surge = 1.0 + (pr_surge - 1.0) * f->flow_f * f->flow_f;
    /* isentropic efficiency island, fouling factor f1 */
    double x = phi_u / (p->phi_eta * nc) - 1.0;
    double dn = nc - 1.0;
    double eta = p->eta_pk * (1.0 - p->e_eta * x * x - p->k_eta_n * dn * dn) * f->eta_c_f;
    /* delivery temperature: T2 = T1 (1 + (PR^((g-1)/g) - 1) / eta) */
    double t2 = p->tamb * (1.0 + (pow(pr, (p->ga - 1.0) / p->ga) - 1.0) / eta);
    /* mass flow from corrected flow: w = phi wc_d (p1/pref) sqrt(Tref/T1) */
    double wc = phi * p->wc_d * (p1 / 101325.0) * sqrt(288.15 / p->tamb);
    a->n = n;
    a->p1 = p1;
    a->phi = phi;
    a->wc = wc;
    a->eta_c = eta;
    a->t2 = t2;
    a->sm = pr_surge / pr - 1.0;
    a->pc = wc * p->cpa * (t2 - p->tamb);            /* compressor power [W] */
}

/* Cooling bleed from compressor delivery to the turbine rotor (choked orifice) [kg/s]. */
static double bleed(const GtParams *p, double p2, double t2)
{
    return p->k_b * p2 / sqrt(t2);
}

/* Combustor inlet flow through the liner pressure loss dp = zeta w^2 / rho2 [kg/s]. */
static double combustor_flow(const GtParams *p, double p2, double t2, double p3)
{
    double dp = p2 - p3;
    double rho2 = p2 / (p->ra * t2);
    if (dp >= 0.0) return sqrt(rho2 * dp / p->zeta_cc);
    return -sqrt(-rho2 * dp / p->zeta_cc);           /* reverse flow: flagged by envelope */
}

/* Compressor turbine: Stodola flow, isentropic efficiency vs blade-speed ratio, power. */
static void turbine(const GtParams *p, const Faults *f, double n, double p3, double t3,
                    double p4, Aux *a)
{
    double r = p4 / p3;                              /* inverse expansion ratio */
    double r2 = r * r;
    double st = r2 < 1.0 ? sqrt(1.0 - r2) : 0.0;
    /* Stodola ellipse: w = K p3 / sqrt(T3) sqrt(1 - (p4/p3)^2); f3 leak adds capacity */
    double w_work = p->k_t * p3 / sqrt(t3) * st;
    double wleak = w_work * f->leak;                 /* f3: gas bypassing the rotor */
    double dhs = p->cpg * t3 * (1.0 - pow(r, (p->gg - 1.0) / p->gg)); /* isentropic dh */
    if (dhs < 1.0) dhs = 1.0;
    double nu = n / sqrt(dhs / p->dh_sd) - 1.0;     /* blade-speed ratio off design */
    double eta = p->eta_td * (1.0 - p->k_nu * nu * nu) * f->eta_t_f;
    double pt = w_work * eta * dhs;                  /* turbine power [W] */
    a->wt = w_work + wleak;
    a->wleak = wleak;
    a->eta_t = eta;
    a->pt = pt;
    a->t4t = t3 - eta * dhs / p->cpg;                /* rotor exit temperature [K] */
}

/* Butterfly valve to ambient: compressible orifice, effective area vs angle [kg/s]. */
static double valve_flow(const GtParams *p, double area, double p4, double t4)
{
    double g = p->gg;
    double pr = p->pamb / p4;
    double psi;
    if (pr <= p->pr_crit) {
        psi = p->psi_crit;                           /* choked */
    } else if (pr < 1.0) {
        psi = sqrt(2.0 * g / (g - 1.0) * (pow(pr, 2.0 / g) - pow(pr, (g + 1.0) / g)));
    } else {
        psi = 0.0;
    }
    return area * p4 / sqrt(p->rg * t4) * psi;
}

/* Right-hand side of the gas path and shaft: dx for omega, p2, p3, m3, p4. */
static void derivs(const GtParams *p, const Faults *f, const double *x, double wf, double area,
                   double *dx, Aux *a)
{
    double omega = x[X_OMEGA], p2 = x[X_P2], p3 = x[X_P3], m3 = x[X_M3], p4 = x[X_P4];
    compressor(p, f, omega, p2, a);
    a->wb = bleed(p, p2, a->t2);
    a->t3 = p3 * p->v3 / (p->rg * m3);               /* combustor gas temperature [K] */
    a->wcc = combustor_flow(p, p2, a->t2, p3);
    turbine(p, f, a->n, p3, a->t3, p4, a);
    /* exit duct: adiabatic mixing of rotor exit gas, rotor leak and cooling bleed */
    double h_in = (a->wt - a->wleak) * p->cpg * a->t4t + a->wleak * p->cpg * a->t3
        + a->wb * p->cpa * a->t2;
    a->t4 = h_in / ((a->wt + a->wb) * p->cpg);
    a->wv = valve_flow(p, area, p4, a->t4);
    a->q = p->eta_b * wf * p->lhv;                   /* heat release [W] */
    a->ploss = p->ploss_d * a->n * a->n;             /* bearings + windage [W] */
    /* shaft: J omega domega/dt = Pt - Pc - Ploss */
    a->domega = (a->pt - a->pc - a->ploss) / (p->inertia * omega);
    dx[X_OMEGA] = a->domega;
    /* delivery plenum (adiabatic filling, gas at T2): dp2/dt = g R T2 / V2 (wc - wb - wcc) */
    dx[X_P2] = p->ga * p->ra * a->t2 / p->v2 * (a->wc - a->wb - a->wcc);
    /* combustor energy: V3/(g-1) dp3/dt = wcc cpa T2 + Q - wt cpg T3 */
    dx[X_P3] = (p->gg - 1.0) / p->v3
        * (a->wcc * p->cpa * a->t2 + a->q - a->wt * p->cpg * a->t3);
    /* combustor mass: dm3/dt = wcc + wf - wt */
    dx[X_M3] = a->wcc + wf - a->wt;
    /* exit duct (adiabatic, gas at T4): dp4/dt = g R T4 / V4 (wt + wb - wv) */
    dx[X_P4] = p->gg * p->rg * a->t4 / p->v4 * (a->wt + a->wb - a->wv);
}

/* PI speed governor with fuel limits and conditional-integration anti-windup; returns the
 * fuel demand [kg/s] and advances the integrator over h. */
static double governor(const GtParams *p, double *x, double h)
{
    double e = p->n_ref - x[X_OMEGA] / p->omega_d;  /* speed error [-] */
    double u = x[X_XI] + p->kp * e;
    int sat_hi = u >= p->wf_max, sat_lo = u <= p->wf_min;
    if (sat_hi) u = p->wf_max;
    if (sat_lo) u = p->wf_min;
    if (!((sat_hi && e > 0.0) || (sat_lo && e < 0.0))) x[X_XI] += p->ki * e * h;
    return u;
}

/* Fuel actuator: first-order lag with stiction (breakaway band fs) and Coulomb friction
 * (band fc) on the drive error.  Stuck until |u - wf| > fs; while moving it relaxes with
 * tau_a towards u - fc sign(u - wf) and sticks when the error falls inside the fc band. */
static void actuator(const GtParams *p, const Faults *f, double *x, double u, double h)
{
    double e = u - x[X_WF];
    double fs = f->fs > f->fc ? f->fs : f->fc;
    if (x[X_STUCK] > 0.5) {
        if (fabs(e) <= fs) return;
        x[X_STUCK] = 0.0;
    }
    if (fabs(e) <= f->fc) {
        x[X_STUCK] = f->fc > 0.0 ? 1.0 : 0.0;
        if (f->fc <= 0.0) x[X_WF] += e * (1.0 - exp(-h / p->tau_a));
        return;
    }
    double target = u - (e > 0.0 ? f->fc : -f->fc);
    x[X_WF] = target + (x[X_WF] - target) * exp(-h / p->tau_a);
    if (x[X_WF] < 0.0) x[X_WF] = 0.0;
}

static void set_faults(const GtParams *p, const double *s, Faults *f)
{
    f->flow_f = 1.0 - s[0] * p->f1_flow;
    f->eta_c_f = 1.0 - s[0] * p->f1_eta;
    f->drift = s[1] * p->f2_drift;
    f->eta_t_f = 1.0 - s[2] * p->f3_eta;
    f->leak = s[2] * p->f3_leak;
    f->fs = p->fs0 + s[3] * p->f4_fs;
    f->fc = p->fc0 + s[3] * p->f4_fc;
}

/* Envelope check on one evaluation; returns a violation code and fills value / limit. */
static int envelope(const GtParams *p, const double *x, const Aux *a, double wf_dem,
                    double *val, double *lim)
{
    double chk[8] = {a->n, a->wc, a->wcc, a->wt, a->wv, a->t2, a->t3, a->t4};
    for (int i = 0; i < 8; i++) {
        if (!isfinite(chk[i])) { *val = chk[i]; *lim = (double)i; return E_NAN; }
    }
    for (int i = 0; i < NDYN; i++) {
        if (!isfinite(x[i])) { *val = x[i]; *lim = (double)(100 + i); return E_NAN; }
    }
    if (a->sm < p->sm_min) { *val = a->sm; *lim = p->sm_min; return E_SURGE; }
    if (a->n > p->n_max) { *val = a->n; *lim = p->n_max; return E_OVERSPEED; }
    if (a->n < p->n_min) { *val = a->n; *lim = p->n_min; return E_UNDERSPEED; }
    if (a->t3 > p->tit_max) { *val = a->t3; *lim = p->tit_max; return E_TIT_HIGH; }
    double flows[4] = {a->wc, a->wcc, a->wt, a->wv};
    for (int i = 0; i < 4; i++) {
        if (flows[i] < 0.0) { *val = flows[i]; *lim = (double)i; return E_NEG_FLOW; }
    }
    if (a->wcc > 0.0 && x[X_WF] / a->wcc < p->far_min) {
        *val = x[X_WF] / a->wcc; *lim = p->far_min; return E_FLAMEOUT;
    }
    if (wf_dem <= p->wf_min && a->t3 < p->tit_min_fuel_limit) {
        *val = a->t3; *lim = p->tit_min_fuel_limit; return E_FUEL_LIMIT;
    }
    if (wf_dem >= p->wf_max && a->n < p->n_ref - 0.02) {
        *val = a->n; *lim = p->n_ref - 0.02; return E_FUEL_LIMIT;
    }
    if (x[X_P4] <= p->pamb) { *val = x[X_P4]; *lim = p->pamb; return E_PRESSURE; }
    return E_OK;
}

static void write_row(const GtParams *p, const double *x, const Aux *a, const Faults *f,
                      double av, double area, double wf_dem, const double *z, double *o)
{
    /* published measurements: sensor states + Gaussian noise (+ thermocouple drift) */
    o[O_AV_M] = av + p->sig_av * z[0];
    o[O_FF_M] = x[X_WF] + p->sig_ff * z[1];
    o[O_QOC_M] = x[X_SQ] + p->sig_q * z[2];
    o[O_TOC_M] = x[X_TC] + f->drift + p->sig_t * z[3];
    o[O_POCC_M] = x[X_SP3] + p->sig_pocc * z[4];
    o[O_PCCB_M] = x[X_SP2] + p->sig_pccb * z[5];
    /* true internal state */
    o[O_AV] = av;
    o[O_OMEGA] = x[X_OMEGA];
    o[O_N] = a->n;
    o[O_WC] = a->wc;
    o[O_WB] = a->wb;
    o[O_WCC] = a->wcc;
    o[O_WT] = a->wt;
    o[O_WV] = a->wv;
    o[O_WF] = x[X_WF];
    o[O_WF_DEM] = wf_dem;
    o[O_T1] = p->tamb;
    o[O_T2] = a->t2;
    o[O_T3] = a->t3;
    o[O_T4] = a->t4;
    o[O_P1] = a->p1;
    o[O_P2] = x[X_P2];
    o[O_P3] = x[X_P3];
    o[O_P4] = x[X_P4];
    o[O_PC] = a->pc;
    o[O_PT] = a->pt;
    o[O_PLOSS] = a->ploss;
    o[O_Q] = a->q;
    o[O_DOMEGA] = a->domega;
    o[O_QC] = a->pc / x[X_OMEGA];
    o[O_SM] = a->sm;
    o[O_ETA_C] = a->eta_c;
    o[O_ETA_T] = a->eta_t;
    o[O_PHI] = a->phi;
    o[O_TOC_SENSOR] = x[X_TC];
    o[O_DRIFT] = f->drift;
    o[O_T4T] = a->t4t;
    o[O_WLEAK] = a->wleak;
    o[O_AREA] = area;
    o[O_XI] = x[X_XI];
    o[O_M3] = x[X_M3];
    o[O_STUCK] = x[X_STUCK];
}

/* ---------------------------------------------------------------- public API ----------- */

int gt_nx(void) { return NX; }
int gt_nout(void) { return NOUT; }
int gt_nparams(void) { return (int)(sizeof(GtParams) / sizeof(double)); }

/*
 * Advance the plant through n samples.
 *   x      [NX]     state at t_0 of the block, updated to t_n (or to the failing substep)
 *   av     [n]      valve angle per sample [rad]
 *   fault  [n*4]    severities of f1..f4 per sample (multiples of the nominal size)
 *   noise  [n*6]    standard normal draws per sample (av, ff, qoc, toc, pocc, pccb)
 *   out    [n*NOUT] one row per sample (state at t_k)
 *   err    [3]      on violation: code, value, limit
 *   wf_dem [1]      governor fuel demand carried between calls (in/out)
 * Returns the number of complete rows written (n when no envelope violation occurred).
 */
long gt_block(const GtParams *p, double *x, long n, const double *av, const double *fault,
              const double *noise, double *out, double *err, double *wf_dem)
{
    int nsub = (int)p->nsub;
    double h = p->ts / nsub;
    double a_tc = 1.0 - exp(-h / p->tau_tc), a_p = 1.0 - exp(-h / p->tau_p);
    double a_q = 1.0 - exp(-h / p->tau_q);
    double k1[NDYN], k2[NDYN], k3[NDYN], k4[NDYN], xs[NX];
    Aux a, b;
    Faults f;
    err[0] = 0.0;
    for (long k = 0; k < n; k++) {
        double area = p->a_leak + p->a_valve * (1.0 - cos(av[k]));
        set_faults(p, fault + 4 * k, &f);
        for (int s = 0; s < nsub; s++) {
            double wf = x[X_WF];
            derivs(p, &f, x, wf, area, k1, &a);
            double val = 0.0, lim = 0.0;
            int code = envelope(p, x, &a, *wf_dem, &val, &lim);
            if (code != E_OK) {
                err[0] = code; err[1] = val; err[2] = lim;
                return k;
            }
            if (s == 0) write_row(p, x, &a, &f, av[k], area, *wf_dem, noise + 6 * k,
                                  out + (long)NOUT * k);
            /* classical RK4 on the gas path and shaft, fuel flow held over the substep */
            memcpy(xs, x, sizeof(xs));
            for (int i = 0; i < NDYN; i++) xs[i] = x[i] + 0.5 * h * k1[i];
            derivs(p, &f, xs, wf, area, k2, &b);
            for (int i = 0; i < NDYN; i++) xs[i] = x[i] + 0.5 * h * k2[i];
            derivs(p, &f, xs, wf, area, k3, &b);
            for (int i = 0; i < NDYN; i++) xs[i] = x[i] + h * k3[i];
            derivs(p, &f, xs, wf, area, k4, &b);
            for (int i = 0; i < NDYN; i++)
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            /* sensors: first-order lags, input held over the substep (exact discretisation) */
            x[X_TC] += a_tc * (a.t2 - x[X_TC]);
            x[X_SP3] += a_p * (x[X_P3] - x[X_SP3]);
            x[X_SP2] += a_p * (x[X_P2] - x[X_SP2]);
            x[X_SQ] += a_q * (a.pc / x[X_OMEGA] - x[X_SQ]);
            /* digital governor and fuel actuator at the substep rate */
            *wf_dem = governor(p, x, h);
            actuator(p, &f, x, *wf_dem, h);
        }
    }
    return n;
}

/* Batch of independent runs with the same parameters; arrays are stacked run-major.
 * status[r] = rows written for run r; err[3 r .. 3 r + 2] its violation. */
void gt_batch(const GtParams *p, long nruns, double *x, long n, const double *av,
              const double *fault, const double *noise, double *out, double *err,
              double *wf_dem, long *status)
{
    for (long r = 0; r < nruns; r++) {
        status[r] = gt_block(p, x + (long)NX * r, n, av + n * r, fault + 4 * n * r,
                             noise + 6 * n * r, out + (long)NOUT * n * r, err + 3 * r,
                             wf_dem + r);
    }
}

/* Right-hand side at one state (diagnostics: Jacobians, balance checks).
 *   dx [NDYN]: d/dt of omega, p2, p3, m3, p4;  row [NOUT]: algebraic variables (noise-free). */
void gt_derivs(const GtParams *p, const double *x, double wf, double av, const double *fault,
               double *dx, double *row)
{
    Faults f;
    Aux a;
    double z[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    double area = p->a_leak + p->a_valve * (1.0 - cos(av));
    double xs[NX];
    memcpy(xs, x, sizeof(xs));
    set_faults(p, fault, &f);
    derivs(p, &f, xs, wf, area, dx, &a);
    write_row(p, xs, &a, &f, av, area, wf, z, row);
}
