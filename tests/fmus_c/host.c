/* A C host, as a non-Python tool would be: loads an unzipped co-simulation FMU with dlopen, instantiates it,
 * sets Real (Float64) inputs, steps, and prints Real outputs after each step. FMI 2.0, or FMI 3.0 when
 * compiled with -DHOST_FMI=3.
 * usage: host FMU_DIR MODEL_IDENTIFIER GUID STEPS STEP_SIZE "vr=value,..." "vr,vr,..." */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if HOST_FMI == 3
#include "fmi3Functions.h"
#else
#include "fmi2Functions.h"
#endif

#if HOST_FMI == 3
static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[host] %d: %s\n", (int)status, message);
}
#else
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s] %d: ", name ? name : "", (int)status);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}
#endif

#define GET(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 2; }

int main(int argc, char **argv) {
    char path[4096], resources[4096], *item, *save;
    unsigned int in_vr[32], out_vr[32];   /* fmi2ValueReference, fmi3ValueReference */
    double in_value[32], out_value[32];
    size_t n_in = 0, n_out = 0, i;
    int k, steps;
    double h;
    void *lib;
    if (argc != 8) { fprintf(stderr, "usage: host FMU_DIR ID GUID STEPS H IN OUT\n"); return 2; }
#if HOST_FMI == 3
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);   /* FMI 3.0: a path, not a URI */
#else
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[1]);
#endif
    steps = atoi(argv[4]);
    h = atof(argv[5]);
    for (item = strtok_r(argv[6], ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        in_vr[n_in] = (unsigned int)atoi(item);
        in_value[n_in++] = atof(strchr(item, '=') + 1);
    }
    for (item = strtok_r(argv[7], ",", &save); item; item = strtok_r(NULL, ",", &save))
        out_vr[n_out++] = (unsigned int)atoi(item);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 3; }
#if HOST_FMI == 3
    {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        fmi3Instance c3;
        GET(fmi3InstantiateCoSimulation) GET(fmi3EnterInitializationMode) GET(fmi3ExitInitializationMode)
        GET(fmi3SetFloat64) GET(fmi3GetFloat64) GET(fmi3DoStep) GET(fmi3Terminate) GET(fmi3FreeInstance)
        c3 = fmi3InstantiateCoSimulation("host", argv[3], resources, fmi3False, fmi3True, fmi3False, fmi3False, NULL,
                                         0, NULL, logger3, NULL);
        if (!c3) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); return 4; }
        if (fmi3EnterInitializationMode(c3, fmi3False, 0.0, 0.0, fmi3False, 0.0) > fmi3Warning ||
            fmi3ExitInitializationMode(c3) > fmi3Warning) {
            fprintf(stderr, "initialization failed\n");
            return 5;
        }
        for (k = 0; k < steps; k++) {
            if (fmi3SetFloat64(c3, in_vr, n_in, in_value, n_in) > fmi3Warning) {
                fprintf(stderr, "set failed\n");
                return 6;
            }
            if (fmi3DoStep(c3, k * h, h, fmi3True, &event, &terminate, &early, &last) > fmi3Warning) {
                fprintf(stderr, "doStep failed\n");
                return 7;
            }
            if (fmi3GetFloat64(c3, out_vr, n_out, out_value, n_out) > fmi3Warning) {
                fprintf(stderr, "get failed\n");
                return 8;
            }
            for (i = 0; i < n_out; i++) printf(i ? ",%.17g" : "%.17g", out_value[i]);
            printf("\n");
        }
        fmi3Terminate(c3);
        fmi3FreeInstance(c3);
    }
#else
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c;
    GET(fmi2Instantiate) GET(fmi2SetupExperiment) GET(fmi2EnterInitializationMode) GET(fmi2ExitInitializationMode)
    GET(fmi2SetReal) GET(fmi2GetReal) GET(fmi2DoStep) GET(fmi2Terminate) GET(fmi2FreeInstance)
    c = fmi2Instantiate("host", fmi2CoSimulation, argv[3], resources, &cb, fmi2False, fmi2True);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 4; }
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning ||
        fmi2EnterInitializationMode(c) > fmi2Warning || fmi2ExitInitializationMode(c) > fmi2Warning) {
        fprintf(stderr, "initialization failed\n");
        return 5;
    }
    for (k = 0; k < steps; k++) {
        if (fmi2SetReal(c, in_vr, n_in, in_value) > fmi2Warning) { fprintf(stderr, "setReal failed\n"); return 6; }
        if (fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning) { fprintf(stderr, "doStep failed\n"); return 7; }
        if (fmi2GetReal(c, out_vr, n_out, out_value) > fmi2Warning) { fprintf(stderr, "getReal failed\n"); return 8; }
        for (i = 0; i < n_out; i++) printf(i ? ",%.17g" : "%.17g", out_value[i]);
        printf("\n");
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
#endif
    return 0;
}
