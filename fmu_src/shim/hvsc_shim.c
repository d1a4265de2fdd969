/* The binary of the project's FMI 2.0 FMUs: a shim that lets hosts which are not Python processes load them.
 *
 * pythonfmu's wrapper (binaries/linux64/<id>_pythonfmu.so beside this file) calls into libpython but is not
 * linked to it. On its first call the shim looks for a Python runtime in the process (Py_IsInitialized);
 * in a host without one (a C or C++ program) it loads the libpython named in resources/hvsc_python.cfg
 * (or $HVSC_LIBPYTHON) with RTLD_GLOBAL and puts that configuration's sys.path entries (and
 * $HVSC_PYTHONPATH) on PYTHONPATH before the wrapper starts the interpreter. In a Python host nothing
 * is loaded and the host's own interpreter runs the FMU, as without the shim. Then it loads the wrapper
 * and forwards every FMI 2.0 co-simulation call to it.
 *
 * It also works around a use-after-free in pythonfmu 0.7's teardown: the wrapper keeps its interpreter
 * state in a global std::shared_ptr, whose static destructor (an exit handler) frees it, and then its
 * destructor function finalizePythonInterpreter resets the same pointer again, decrementing a count in
 * freed memory. That corrupts the heap: glibc aborts ("corrupted double-linked list", "corrupted unsorted
 * chunks") at exit or when the library is unloaded, now and then. The shim calls finalizePythonInterpreter
 * (found by the offset the build records, `finalize_offset`, since the symbol is not exported) from an exit
 * handler registered after the wrapper's, so it runs first, while the state is alive; it leaves the pointer
 * empty, and both later resets do nothing. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#define PATH_LEN 4096
static void *wrapper;
static char error[PATH_LEN + 256];
static void (*finalize)(void);

static void finalize_first(void) {
    if (finalize) finalize();
    finalize = NULL;
}

static void config_value(const char *cfg, const char *key, char *out, size_t size) {
    FILE *f = fopen(cfg, "r");
    char line[4 * PATH_LEN];
    size_t n = strlen(key);
    out[0] = 0;
    if (!f) return;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, key, n) == 0 && line[n] == '=') {
            line[strcspn(line, "\r\n")] = 0;
            snprintf(out, size, "%s", line + n + 1);
            break;
        }
    }
    fclose(f);
}

static void prepend_env(const char *name, const char *value) {
    const char *old = getenv(name);
    char *joined;
    if (!value[0]) return;
    if (!old || !old[0]) { setenv(name, value, 1); return; }
    joined = malloc(strlen(value) + strlen(old) + 2);
    if (!joined) return;
    sprintf(joined, "%s:%s", value, old);
    setenv(name, joined, 1);
    free(joined);
}

static int load(void) {
    Dl_info self;
    char here[PATH_LEN], dir[PATH_LEN], base[PATH_LEN], cfg[PATH_LEN + 64], lib[PATH_LEN], path[4 * PATH_LEN];
    char target[2 * PATH_LEN];
    const char *env;
    char *dot;
    if (wrapper) return 1;
    if (!dladdr((void *)&load, &self) || !self.dli_fname) { snprintf(error, sizeof error, "dladdr failed"); return 0; }
    snprintf(here, sizeof here, "%s", self.dli_fname);
    snprintf(dir, sizeof dir, "%s", dirname(here));
    snprintf(here, sizeof here, "%s", self.dli_fname);
    snprintf(base, sizeof base, "%s", basename(here));
    if ((dot = strrchr(base, '.'))) *dot = 0;
    snprintf(cfg, sizeof cfg, "%s/../../resources/hvsc_python.cfg", dir);
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {   /* no Python in this process: bring one */
        env = getenv("HVSC_LIBPYTHON");
        if (env && env[0]) snprintf(lib, sizeof lib, "%s", env); else config_value(cfg, "libpython", lib, sizeof lib);
        if (!lib[0] || !dlopen(lib, RTLD_NOW | RTLD_GLOBAL)) {
            snprintf(error, sizeof error, "cannot load libpython '%s' (%s): set HVSC_LIBPYTHON", lib, dlerror());
            return 0;
        }
        config_value(cfg, "pythonpath", path, sizeof path);
        prepend_env("PYTHONPATH", path);
        env = getenv("HVSC_PYTHONPATH");
        if (env) prepend_env("PYTHONPATH", env);
        if (!getenv("PYTHONHOME")) {
            config_value(cfg, "pythonhome", path, sizeof path);
            if (path[0]) setenv("PYTHONHOME", path, 1);
        }
    }
    snprintf(target, sizeof target, "%s/%s_pythonfmu.so", dir, base);
    wrapper = dlopen(target, RTLD_NOW | RTLD_LOCAL);
    if (!wrapper) { snprintf(error, sizeof error, "cannot load %s: %s", target, dlerror()); return 0; }
    config_value(cfg, "finalize_offset", path, sizeof path);
    if (path[0]) {
        Dl_info info;
        void *known = dlsym(wrapper, "fmi2Instantiate");
        if (known && dladdr(known, &info) && info.dli_fbase) {
            finalize = (void (*)(void))((char *)info.dli_fbase + strtoul(path, NULL, 0));
            atexit(finalize_first);   /* runs before the wrapper's own exit handlers, registered earlier */
        }
    }
    return 1;
}

static void *resolve(const char *name) {
    return load() ? dlsym(wrapper, name) : NULL;
}

#define CALL(name, ...) { name##TYPE *f = (name##TYPE *)resolve(#name); return f ? f(__VA_ARGS__) : fmi2Error; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    fmi2InstantiateTYPE *f = (fmi2InstantiateTYPE *)resolve("fmi2Instantiate");
    if (!f) {
        if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Fatal, "logStatusFatal", "%s", error);
        else fprintf(stderr, "hvsc_shim: %s\n", error);
        return NULL;
    }
    return f(name, type, guid, resources, cb, visible, logging);
}

void fmi2FreeInstance(fmi2Component c) {
    fmi2FreeInstanceTYPE *f = (fmi2FreeInstanceTYPE *)resolve("fmi2FreeInstance");
    if (f) f(c);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
    CALL(fmi2SetDebugLogging, c, on, n, cat)
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol, fmi2Real t0, fmi2Boolean stop_on,
                               fmi2Real stop) CALL(fmi2SetupExperiment, c, tol_on, tol, t0, stop_on, stop)
fmi2Status fmi2EnterInitializationMode(fmi2Component c) CALL(fmi2EnterInitializationMode, c)
fmi2Status fmi2ExitInitializationMode(fmi2Component c) CALL(fmi2ExitInitializationMode, c)
fmi2Status fmi2Terminate(fmi2Component c) CALL(fmi2Terminate, c)
fmi2Status fmi2Reset(fmi2Component c) CALL(fmi2Reset, c)
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
    CALL(fmi2GetReal, c, vr, n, v)
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
    CALL(fmi2GetInteger, c, vr, n, v)
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
    CALL(fmi2GetBoolean, c, vr, n, v)
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
    CALL(fmi2GetString, c, vr, n, v)
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
    CALL(fmi2SetReal, c, vr, n, v)
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
    CALL(fmi2SetInteger, c, vr, n, v)
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
    CALL(fmi2SetBoolean, c, vr, n, v)
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
    CALL(fmi2SetString, c, vr, n, v)
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) CALL(fmi2GetFMUstate, c, s)
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) CALL(fmi2SetFMUstate, c, s)
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) CALL(fmi2FreeFMUstate, c, s)
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
    CALL(fmi2SerializedFMUstateSize, c, s, n)
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
    CALL(fmi2SerializeFMUstate, c, s, b, n)
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
    CALL(fmi2DeSerializeFMUstate, c, b, n, s)
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
    CALL(fmi2GetDirectionalDerivative, c, u, nu, z, nz, dv, dz)
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
    CALL(fmi2SetRealInputDerivatives, c, vr, n, order, v)
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[])
    CALL(fmi2GetRealOutputDerivatives, c, vr, n, order, v)
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) CALL(fmi2DoStep, c, t, h, no_prior)
fmi2Status fmi2CancelStep(fmi2Component c) CALL(fmi2CancelStep, c)
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) CALL(fmi2GetStatus, c, s, v)
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) CALL(fmi2GetRealStatus, c, s, v)
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
    CALL(fmi2GetIntegerStatus, c, s, v)
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
    CALL(fmi2GetBooleanStatus, c, s, v)
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
    CALL(fmi2GetStringStatus, c, s, v)
