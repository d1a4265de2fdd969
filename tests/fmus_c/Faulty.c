/* A C FMU that fails on purpose, for the tests of the master's failure handling: it outputs its time
 * y [s] and, on the first step that ends after fail_at, does what `mode` says: 0 nothing, 1 returns
 * fmi2Discard, 2 fmi2Error, 3 fmi2Fatal, 4 dereferences a null pointer (a segfault), 5 hangs, 6 outputs
 * y = NaN. Value
 * references: 0 u [1] input (unused), 1 y [s] output, 2 fail_at [s] parameter, 3 mode parameter. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "fmi2Functions.h"

typedef struct {
    double u, time, fail_at;
    int mode;
    const fmi2CallbackFunctions *cb;
    char name[64];
} Faulty;

static void say(Faulty *f, fmi2Status status, const char *message) {
    if (f->cb && f->cb->logger) f->cb->logger(f->cb->componentEnvironment, f->name, status, "error", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Faulty *f = (Faulty *)calloc(1, sizeof(Faulty));
    if (!f) return NULL;
    f->cb = cb;
    f->fail_at = 0.05;
    strncpy(f->name, name ? name : "", sizeof f->name - 1);
    return f;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                               fmi2Real stop) { ((Faulty *)c)->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Faulty *f = (Faulty *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = f->u;
        else if (vr[i] == 1) v[i] = f->time;
        else if (vr[i] == 2) v[i] = f->fail_at;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Faulty *f = (Faulty *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) f->u = v[i];
        else if (vr[i] == 2) f->fail_at = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] != 3) return fmi2Error; v[i] = ((Faulty *)c)->mode; }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] != 3) return fmi2Error; ((Faulty *)c)->mode = v[i]; }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Faulty *f = (Faulty *)c;
    if (t + h > f->fail_at + 1e-12) {
        switch (f->mode) {
        case 1: say(f, fmi2Discard, "cannot take this step"); return fmi2Discard;
        case 2: say(f, fmi2Error, "an error on purpose"); return fmi2Error;
        case 3: say(f, fmi2Fatal, "a fatal error on purpose"); return fmi2Fatal;
        case 4: { volatile int *nowhere = NULL; *nowhere = 1; break; }
        case 5: for (;;) pause();
        case 6: f->time = NAN; return fmi2OK;
        default: break;
        }
    }
    f->time = t + h;
    return fmi2OK;
}

#include "fmi2_unsupported.h"
