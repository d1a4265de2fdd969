/* The binary of the project's FMUs: a shim that lets hosts which are not Python processes load them. Compiled
 * with -DHVSC_FMI=2 for the FMI 2.0 FMUs (pythonfmu), -DHVSC_FMI=3 for the FMI 3.0 ones (pythonfmu3).
 *
 * pythonfmu's wrapper (binaries/linux64/<id>_pythonfmu.so beside this file; FMI 3.0: binaries/x86_64-linux/,
 * pythonfmu3's) calls into libpython but is not
 * linked to it. On its first call the shim looks for a Python runtime in the process (Py_IsInitialized);
 * in a host without one (a C or C++ program) it loads the libpython named in resources/hvsc_python.cfg
 * (or $HVSC_LIBPYTHON) with RTLD_GLOBAL and puts that configuration's sys.path entries (and
 * $HVSC_PYTHONPATH) on PYTHONPATH before the wrapper starts the interpreter. In a Python host nothing
 * is loaded and the host's own interpreter runs the FMU, as without the shim. Then it loads the wrapper
 * and forwards every FMI call to it.
 *
 * It also works around a use-after-free in pythonfmu 0.7's teardown: the wrapper keeps its interpreter
 * state in a global std::shared_ptr, whose static destructor (an exit handler) frees it, and then its
 * destructor function finalizePythonInterpreter resets the same pointer again, decrementing a count in
 * freed memory. That corrupts the heap: glibc aborts ("corrupted double-linked list", "corrupted unsorted
 * chunks") at exit or when the library is unloaded, now and then. The shim calls finalizePythonInterpreter
 * (found by the offset the build records, `finalize_offset`, since the symbol is not exported) from an exit
 * handler registered after the wrapper's, so it runs first, while the state is alive; it leaves the pointer
 * empty, and both later resets do nothing. pythonfmu3's wrapper keeps its state the same way. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <libgen.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if HVSC_FMI == 3
#include "fmi3Functions.h"
#define FAILED fmi3Error
#define KNOWN "fmi3InstantiateCoSimulation"
#else
#include "fmi2Functions.h"
#define FAILED fmi2Error
#define KNOWN "fmi2Instantiate"
#endif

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
        void *known = dlsym(wrapper, KNOWN);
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

/* each function's address is looked up once: dlsym at every call was a sixth of a getReal's cost */
#define CALL(name, ...) { static name##TYPE *f; if (!f) f = (name##TYPE *)resolve(#name); \
                          return f ? f(__VA_ARGS__) : FAILED; }

#if HVSC_FMI == 3
const char *fmi3GetVersion(void) { return fmi3Version; }

static void cannot_load(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    if (log) log(env, fmi3Fatal, "logStatusFatal", error);
    else fprintf(stderr, "hvsc_shim: %s: %s\n", name ? name : "", error);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean events, fmi3Boolean early,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
    fmi3InstantiateCoSimulationTYPE *f = (fmi3InstantiateCoSimulationTYPE *)resolve("fmi3InstantiateCoSimulation");
    if (!f) { cannot_load(name, env, log); return NULL; }
    return f(name, token, resources, visible, logging, events, early, required, n_required, env, log, update);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    fmi3InstantiateModelExchangeTYPE *f = (fmi3InstantiateModelExchangeTYPE *)resolve("fmi3InstantiateModelExchange");
    if (!f) { cannot_load(name, env, log); return NULL; }
    return f(name, token, resources, visible, logging, env, log);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    fmi3InstantiateScheduledExecutionTYPE *f =
        (fmi3InstantiateScheduledExecutionTYPE *)resolve("fmi3InstantiateScheduledExecution");
    if (!f) { cannot_load(name, env, log); return NULL; }
    return f(name, token, resources, visible, logging, env, log, clock, lock, unlock);
}

void fmi3FreeInstance(fmi3Instance c) {
    fmi3FreeInstanceTYPE *f = (fmi3FreeInstanceTYPE *)resolve("fmi3FreeInstance");
    if (f) f(c);
}

/* the rest, as fmi3FunctionTypes.h declares them */
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories, const fmi3String
    categories[]) CALL(fmi3SetDebugLogging, c, loggingOn, nCategories, categories)
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
    fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
    CALL(fmi3EnterInitializationMode, c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) CALL(fmi3ExitInitializationMode, c)
fmi3Status fmi3EnterEventMode(fmi3Instance c) CALL(fmi3EnterEventMode, c)
fmi3Status fmi3Terminate(fmi3Instance c) CALL(fmi3Terminate, c)
fmi3Status fmi3Reset(fmi3Instance c) CALL(fmi3Reset, c)
fmi3Status fmi3GetFloat32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Float32 values[], size_t nValues)
    CALL(fmi3GetFloat32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Float64 values[], size_t nValues)
    CALL(fmi3GetFloat64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetInt8(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, fmi3Int8
    values[], size_t nValues) CALL(fmi3GetInt8, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetUInt8(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3UInt8 values[], size_t nValues) CALL(fmi3GetUInt8, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetInt16(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Int16 values[], size_t nValues) CALL(fmi3GetInt16, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetUInt16(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3UInt16 values[], size_t nValues) CALL(fmi3GetUInt16, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Int32 values[], size_t nValues) CALL(fmi3GetInt32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetUInt32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3UInt32 values[], size_t nValues) CALL(fmi3GetUInt32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Int64 values[], size_t nValues) CALL(fmi3GetInt64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3UInt64 values[], size_t nValues) CALL(fmi3GetUInt64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Boolean values[], size_t nValues)
    CALL(fmi3GetBoolean, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3String values[], size_t nValues) CALL(fmi3GetString, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, size_t
    valueSizes[], fmi3Binary values[], size_t nValues)
    CALL(fmi3GetBinary, c, valueReferences, nValueReferences, valueSizes, values, nValues)
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Clock values[]) CALL(fmi3GetClock, c, valueReferences, nValueReferences, values)
fmi3Status fmi3SetFloat32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Float32 values[], size_t nValues)
    CALL(fmi3SetFloat32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Float64 values[], size_t nValues)
    CALL(fmi3SetFloat64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetInt8(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Int8 values[], size_t nValues) CALL(fmi3SetInt8, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetUInt8(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3UInt8 values[], size_t nValues) CALL(fmi3SetUInt8, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetInt16(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Int16 values[], size_t nValues) CALL(fmi3SetInt16, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetUInt16(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3UInt16 values[], size_t nValues) CALL(fmi3SetUInt16, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Int32 values[], size_t nValues) CALL(fmi3SetInt32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetUInt32(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3UInt32 values[], size_t nValues) CALL(fmi3SetUInt32, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Int64 values[], size_t nValues) CALL(fmi3SetInt64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3UInt64 values[], size_t nValues) CALL(fmi3SetUInt64, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Boolean values[], size_t nValues)
    CALL(fmi3SetBoolean, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3String values[], size_t nValues) CALL(fmi3SetString, c, valueReferences, nValueReferences, values, nValues)
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    size_t valueSizes[], const fmi3Binary values[], size_t nValues)
    CALL(fmi3SetBinary, c, valueReferences, nValueReferences, valueSizes, values, nValues)
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences, const
    fmi3Clock values[]) CALL(fmi3SetClock, c, valueReferences, nValueReferences, values)
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference, size_t*
    nDependencies) CALL(fmi3GetNumberOfVariableDependencies, c, valueReference, nDependencies)
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t
    elementIndicesOfDependent[], fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
    fmi3DependencyKind dependencyKinds[], size_t nDependencies)
    CALL(fmi3GetVariableDependencies, c, dependent, elementIndicesOfDependent, independents,
         elementIndicesOfIndependents, dependencyKinds, nDependencies)
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState* FMUState) CALL(fmi3GetFMUState, c, FMUState)
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState) CALL(fmi3SetFMUState, c, FMUState)
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState* FMUState) CALL(fmi3FreeFMUState, c, FMUState)
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t* size)
    CALL(fmi3SerializedFMUStateSize, c, FMUState, size)
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
    CALL(fmi3SerializeFMUState, c, FMUState, serializedState, size)
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size, fmi3FMUState*
    FMUState) CALL(fmi3DeserializeFMUState, c, serializedState, size, FMUState)
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, const
    fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
    size_t nSensitivity)
    CALL(fmi3GetDirectionalDerivative, c, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity,
         nSensitivity)
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns, const
    fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
    size_t nSensitivity)
    CALL(fmi3GetAdjointDerivative, c, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity,
         nSensitivity)
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) CALL(fmi3EnterConfigurationMode, c)
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) CALL(fmi3ExitConfigurationMode, c)
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
    CALL(fmi3GetIntervalDecimal, c, valueReferences, nValueReferences, intervals, qualifiers)
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
    CALL(fmi3GetIntervalFraction, c, valueReferences, nValueReferences, counters, resolutions, qualifiers)
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3Float64 shifts[]) CALL(fmi3GetShiftDecimal, c, valueReferences, nValueReferences, shifts)
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    fmi3UInt64 counters[], fmi3UInt64 resolutions[])
    CALL(fmi3GetShiftFraction, c, valueReferences, nValueReferences, counters, resolutions)
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Float64 intervals[])
    CALL(fmi3SetIntervalDecimal, c, valueReferences, nValueReferences, intervals)
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
    CALL(fmi3SetIntervalFraction, c, valueReferences, nValueReferences, counters, resolutions)
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3Float64 shifts[]) CALL(fmi3SetShiftDecimal, c, valueReferences, nValueReferences, shifts)
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t nValueReferences,
    const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
    CALL(fmi3SetShiftFraction, c, valueReferences, nValueReferences, counters, resolutions)
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) CALL(fmi3EvaluateDiscreteStates, c)
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean* discreteStatesNeedUpdate, fmi3Boolean*
    terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged, fmi3Boolean*
    valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined, fmi3Float64* nextEventTime)
    CALL(fmi3UpdateDiscreteStates, c, discreteStatesNeedUpdate, terminateSimulation,
         nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged, nextEventTimeDefined,
         nextEventTime)
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) CALL(fmi3EnterContinuousTimeMode, c)
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean*
    enterEventMode, fmi3Boolean* terminateSimulation)
    CALL(fmi3CompletedIntegratorStep, c, noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation)
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) CALL(fmi3SetTime, c, time)
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates)
    CALL(fmi3SetContinuousStates, c, continuousStates, nContinuousStates)
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates)
    CALL(fmi3GetContinuousStateDerivatives, c, derivatives, nContinuousStates)
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators)
    CALL(fmi3GetEventIndicators, c, eventIndicators, nEventIndicators)
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates)
    CALL(fmi3GetContinuousStates, c, continuousStates, nContinuousStates)
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates)
    CALL(fmi3GetNominalsOfContinuousStates, c, nominals, nContinuousStates)
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t* nEventIndicators)
    CALL(fmi3GetNumberOfEventIndicators, c, nEventIndicators)
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t* nContinuousStates)
    CALL(fmi3GetNumberOfContinuousStates, c, nContinuousStates)
fmi3Status fmi3EnterStepMode(fmi3Instance c) CALL(fmi3EnterStepMode, c)
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference valueReferences[], size_t
    nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues)
    CALL(fmi3GetOutputDerivatives, c, valueReferences, nValueReferences, orders, values, nValues)
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean* eventHandlingNeeded, fmi3Boolean*
    terminateSimulation, fmi3Boolean* earlyReturn, fmi3Float64* lastSuccessfulTime)
    CALL(fmi3DoStep, c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint,
         eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
    CALL(fmi3ActivateModelPartition, c, clockReference, activationTime)
#else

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
#endif
