/* y = a u + b at once (true direct feedthrough, declared): two of them close an algebraic loop whose
 * solution is known in closed form. Value references: 0 u input, 1 y output, 2 a, 3 b parameters (tunable). */
#include <stdlib.h>
#include "fmi2Functions.h"
#include "fmi2_plain.h"

typedef struct { double u, a, b; } Feedthrough;

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    Feedthrough *f = (Feedthrough *)calloc(1, sizeof(Feedthrough));
    if (f) f->a = 1.0;
    return f;
}

fmi2Status fmi2Reset(fmi2Component c) { return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Feedthrough *f = (Feedthrough *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: v[i] = f->u; break;
        case 1: v[i] = f->a * f->u + f->b; break;
        case 2: v[i] = f->a; break;
        case 3: v[i] = f->b; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Feedthrough *f = (Feedthrough *)c;
    size_t i;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: f->u = v[i]; break;
        case 2: f->a = v[i]; break;
        case 3: f->b = v[i]; break;
        default: return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) { return fmi2OK; }

#include "fmi2_unsupported.h"
