/* A model that asks to end the simulation, as FMI 2.0 has it: y integrates the input u, count counts the
 * steps; the step that reaches stop_at ends there (its internal time is stop_at, off the communication grid
 * if stop_at is), and doStep returns fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated) true and
 * fmi2GetRealStatus(fmi2LastSuccessfulTime) = stop_at. Value references: 0 u input, 1 y output, 2 stop_at
 * parameter (Real); 0 count output (Integer). */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct { double u, y, stop_at, time; int count, terminated; const fmi2CallbackFunctions *cb; char name[64]; } Stop;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Stop *s = (Stop *)calloc(1, sizeof(Stop));
    if (s) { s->stop_at = 0.7; s->cb = cb; strncpy(s->name, name, sizeof s->name - 1); }
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                               fmi2Real stop) { ((Stop *)c)->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Stop *s = (Stop *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = s->u; break;
        case 1: v[i] = s->y; break;
        case 2: v[i] = s->stop_at; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Stop *s = (Stop *)c;
    size_t i;
    if (s->terminated) return fmi2Error;   /* nothing may be set after the model ended */
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: s->u = v[i]; break;
        case 2: s->stop_at = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        v[i] = ((Stop *)c)->count;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return n ? fmi2Error : fmi2OK; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Stop *s = (Stop *)c;
    double end = t + h;
    if (s->terminated) return fmi2Error;
    if (end >= s->stop_at - 1e-9 * h) end = s->stop_at < end ? s->stop_at : end;
    s->y += s->u * (end - t);
    s->count += 1;
    s->time = end;
    if (end >= s->stop_at - 1e-9 * h) {
        s->terminated = 1;
        s->cb->logger(s->cb->componentEnvironment, s->name, fmi2OK, "logAll", "stop_at reached");
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Stop *)c)->time;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    if (k != fmi2Terminated) return fmi2Discard;
    *v = ((Stop *)c)->terminated;
    return fmi2OK;
}

#define HVSC_STATUS_QUERIES
#include "fmi2_unsupported.h"
