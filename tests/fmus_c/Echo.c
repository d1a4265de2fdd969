/* Outputs that follow the input at once, y_k = u + k, whatever the model description says of them: Echo.xml
 * declares y2 independent of u (it is not), so that a master reading y2 again after setting u shows it. Value
 * references: 0 u input, 1 y1, 2 y2, 3 y3 outputs. */
#include <stdlib.h>
#include "fmi2Functions.h"
#include "fmi2_plain.h"

typedef struct { double u; } Echo;

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    return calloc(1, sizeof(Echo));
}

fmi2Status fmi2Reset(fmi2Component c) { ((Echo *)c)->u = 0.0; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] > 3) return fmi2Error;
        v[i] = ((Echo *)c)->u + vr[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 0) return fmi2Error;
        ((Echo *)c)->u = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) { return fmi2OK; }

#include "fmi2_unsupported.h"
