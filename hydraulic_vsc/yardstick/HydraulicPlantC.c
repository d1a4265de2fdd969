/* A plant FMU written in C, as another modelling tool would export it: the actuator of plant/model.py
 * (eqs 1-6, Table 1) with its own variable names and units (kN, mm, bar), integrated by classical RK4
 * with a fixed 10 us substep. The tests swap it in for the project's plant through a name map and
 * unit-scaled connections. Value references: 0 valve_cmd [1] in; 1 force [kN], 2 position [mm],
 * 3 velocity [m/s], 4 pressure_in [bar], 5 pressure_out [bar] out; 6 valve_lag [s] parameter
 * (0: the spool follows the command at once). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define PSI 6894.757293168
enum { N_STATE = 5 };
static const double k_sp = 12e-5, m_a = 12.0, d_v = 1000.0, C_d = 0.61, w = 2.75e-2, A_i = 6.33e-4,
                    A_o = 6.33e-4, V_i = 0.33e-4, V_o = 0.33e-4, beta = 689e6, rho = 847.0, k_e = 75e3,
                    x_e = 0.0, p_s = 2650 * PSI, p_e = 0.0, dp_lam = 1e4, substep = 1e-5,
                    x_sp_max = 1.2e-3;

typedef struct {
    double y[N_STATE];   /* x [m], v [m/s], p_i [Pa], p_o [Pa], x_sp [m] */
    double u, tau, time;
    const fmi2CallbackFunctions *cb;
    char name[64];
} Plant;

static double spool_target(double u) { return fmin(fmax(k_sp * u, -x_sp_max), x_sp_max); }

static double signed_root(double dp) { return dp / sqrt(sqrt(dp * dp + dp_lam * dp_lam)); }

static void derivatives(const Plant *p, const double *y, double *dy) {
    double g = C_d * w * sqrt(2.0 / rho), q_i, q_o, x_sp = y[4];
    if (x_sp >= 0) { q_i = g * x_sp * signed_root(p_s - y[2]); q_o = g * x_sp * signed_root(y[3] - p_e); }
    else           { q_i = g * x_sp * signed_root(y[2] - p_e); q_o = g * x_sp * signed_root(p_s - y[3]); }
    dy[0] = y[1];
    dy[1] = ((A_i * y[2] - A_o * y[3]) - d_v * y[1] - k_e * (y[0] - x_e)) / m_a;
    dy[2] = beta / V_i * (q_i - A_i * y[1]);
    dy[3] = beta / V_o * (-q_o + A_o * y[1]);
    dy[4] = p->tau > 0 ? (spool_target(p->u) - x_sp) / p->tau : 0.0;
}

static void rk4(Plant *p, double h) {
    double k1[N_STATE], k2[N_STATE], k3[N_STATE], k4[N_STATE], t[N_STATE];
    int i;
    derivatives(p, p->y, k1);
    for (i = 0; i < N_STATE; i++) t[i] = p->y[i] + 0.5 * h * k1[i];
    derivatives(p, t, k2);
    for (i = 0; i < N_STATE; i++) t[i] = p->y[i] + 0.5 * h * k2[i];
    derivatives(p, t, k3);
    for (i = 0; i < N_STATE; i++) t[i] = p->y[i] + h * k3[i];
    derivatives(p, t, k4);
    for (i = 0; i < N_STATE; i++) p->y[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

static void reset(Plant *p) {
    p->y[0] = p->y[1] = p->y[4] = 0.0;
    p->y[2] = p->y[3] = 0.5 * (p_s + p_e);
    p->u = 0.0; p->tau = 0.035; p->time = 0.0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Plant *p;
    if (type != fmi2CoSimulation) return NULL;
    p = (Plant *)calloc(1, sizeof(Plant));
    if (!p) return NULL;
    p->cb = cb;
    strncpy(p->name, name ? name : "", sizeof p->name - 1);
    reset(p);
    return p;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                               fmi2Real stop) { ((Plant *)c)->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Plant *p = (Plant *)c;
    if (p->tau < 0) {
        if (p->cb && p->cb->logger) p->cb->logger(p->cb->componentEnvironment, p->name, fmi2Error, "error",
                                                  "valve_lag must be >= 0");
        return fmi2Error;
    }
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { reset((Plant *)c); return fmi2OK; }

static void apply_command(Plant *p) { if (p->tau <= 0) p->y[4] = spool_target(p->u); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Plant *p = (Plant *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = p->u; break;
        case 1: v[i] = (A_i * p->y[2] - A_o * p->y[3]) / 1e3; break;
        case 2: v[i] = p->y[0] * 1e3; break;
        case 3: v[i] = p->y[1]; break;
        case 4: v[i] = p->y[2] / 1e5; break;
        case 5: v[i] = p->y[3] / 1e5; break;
        case 6: v[i] = p->tau; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Plant *p = (Plant *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) { p->u = v[i]; apply_command(p); }
        else if (vr[i] == 6) p->tau = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Plant *p = (Plant *)c;
    int i, n = (int)ceil(h / substep - 1e-9);
    for (i = 0; i < n; i++) rk4(p, h / n);
    p->time = t + h;
    return fmi2OK;
}

/* No Integer variables; the rest of the API this plant does not support is in fmi2_unsupported.h. */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }
#include "fmi2_unsupported.h"
