/* Every FMI 2.0 type in and out, with no direct feedthrough (each output is set in doStep from the inputs
 * held over the step), for the master's typed access. Value references per type:
 *   Real     0 r input, 1 r_sum output (the integral of r), 2 scale parameter (tunable, r_sum of scale * r),
 *            3 tolerance output (the one setupExperiment gave, 0 if none)
 *   Integer  0 n input, 1 count output (count += inc * n each step), 2 inc parameter (tunable),
 *            3 mode input (Enumeration Mode: 1 off, 2 low, 3 high), 4 level output (the mode of the last step)
 *   Boolean  0 flag input, 1 on output (the flag of the last step)
 *   String   0 label parameter, 1 name output (the label with "!" added) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    double r, r_sum, scale, tolerance;
    int n, count, inc, mode, level, flag, on;
    char label[64], name[80];
} Typed;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Typed *f = (Typed *)calloc(1, sizeof(Typed));
    if (!f) return NULL;
    f->scale = 1.0;
    f->inc = 1;
    f->mode = f->level = 1;
    strcpy(f->label, "typed");
    strcpy(f->name, "typed!");
    return f;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                               fmi2Real stop) {
    ((Typed *)c)->tolerance = tol_on ? tol : 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Typed *f = (Typed *)c;
    snprintf(f->name, sizeof f->name, "%s!", f->label);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Typed *f = (Typed *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) v[i] = f->r;
        else if (vr[i] == 1) v[i] = f->r_sum;
        else if (vr[i] == 2) v[i] = f->scale;
        else if (vr[i] == 3) v[i] = f->tolerance;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Typed *f = (Typed *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 0) f->r = v[i];
        else if (vr[i] == 2) f->scale = v[i];
        else return fmi2Error;
    }
    return fmi2OK;
}

static int *integer(Typed *f, fmi2ValueReference vr) {
    switch (vr) {
    case 0: return &f->n;
    case 1: return &f->count;
    case 2: return &f->inc;
    case 3: return &f->mode;
    case 4: return &f->level;
    default: return NULL;
    }
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        int *p = integer((Typed *)c, vr[i]);
        if (!p) return fmi2Error;
        v[i] = *p;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        int *p = integer((Typed *)c, vr[i]);
        if (!p || vr[i] == 1 || vr[i] == 4) return fmi2Error;
        if (vr[i] == 3 && (v[i] < 1 || v[i] > 3)) return fmi2Error;
        *p = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    Typed *f = (Typed *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > 1) return fmi2Error;
        v[i] = vr[i] == 0 ? f->flag : f->on;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        ((Typed *)c)->flag = v[i] ? 1 : 0;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Typed *f = (Typed *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > 1) return fmi2Error;
        v[i] = vr[i] == 0 ? f->label : f->name;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0 || !v[i]) return fmi2Error;
        strncpy(((Typed *)c)->label, v[i], sizeof ((Typed *)c)->label - 1);
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Typed *f = (Typed *)c;
    f->r_sum += f->scale * f->r * h;
    f->count += f->inc * f->n;
    f->level = f->mode;
    f->on = f->flag;
    return fmi2OK;
}

#define HVSC_BOOLEAN_AND_STRING
#include "fmi2_unsupported.h"
