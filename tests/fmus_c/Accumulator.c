/* x(t_k+1) = x(t_k) + h k u: the state a reset must clear. y = x; k is a tunable parameter.
 * Value references: 0 u input, 1 y output, 2 k parameter. LeakyReset.c builds the same FMU with a reset that
 * restores the parameter but forgets the state, as a careless tool's FMU might. */
#include <stdlib.h>
#include "fmi2Functions.h"
#include "fmi2_plain.h"

typedef struct { double u, x, k; } Accumulator;

static void start(Accumulator *a) { a->u = 0.0; a->x = 0.0; a->k = 1.0; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Accumulator *a = (Accumulator *)calloc(1, sizeof(Accumulator));
    if (a) start(a);
    return a;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Accumulator *a = (Accumulator *)c;
#ifdef INCOMPLETE_RESET
    double x = a->x;
    start(a);
    a->x = x;
#else
    start(a);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Accumulator *a = (Accumulator *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = a->u; break;
        case 1: v[i] = a->x; break;
        case 2: v[i] = a->k; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Accumulator *a = (Accumulator *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: a->u = v[i]; break;
        case 2: a->k = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}


fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Accumulator *a = (Accumulator *)c;
    a->x += h * a->k * a->u;
    return fmi2OK;
}

#include "fmi2_unsupported.h"
