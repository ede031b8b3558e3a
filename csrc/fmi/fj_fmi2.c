/* FMI 2.0 Co-Simulation on the version-independent wrapper (fj_fmu.h; docs/fmi.md): the common and the
 * Co-Simulation functions of the standard. FMU states, directional derivatives, input/output derivatives and
 * asynchronous steps answer fmi2Error with a message (the modelDescription.xml declares none of them). Only Real
 * variables exist. Memory comes from calloc (canNotUseMemoryManagementFunctions = true). */
#include "fmi2Functions.h"
#include "fj_fmu.h"

#include <stdlib.h>
#include <string.h>

#define COMP(fn)                                                                                                    \
    fjf_inst *f = (fjf_inst *)c;                                                                                    \
    static const char *const caller = fn;                                                                           \
    if (!f) return fmi2Error;                                                                                       \
    (void)caller

static void log2_(const fjf_logger *lg, const char *instance, int status, const char *category,
                  const char *message) {
    const fmi2CallbackLogger cb = (fmi2CallbackLogger)lg->cb;
    cb((fmi2ComponentEnvironment)lg->env, instance, (fmi2Status)status, category, "%s", message);
}

static fmi2Status st2(fjf_status s) { return (fmi2Status)s; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    COMP("fmi2SetDebugLogging");
    static const char *const known[] = {"logEvents", "logStatusWarning", "logStatusError"};
    for (size_t i = 0; i < nCategories; ++i) {
        int ok = categories && categories[i];
        if (ok) {
            ok = 0;
            for (size_t k = 0; k < sizeof known / sizeof known[0]; ++k) ok |= strcmp(categories[i], known[k]) == 0;
        }
        if (!ok)
            return st2(fjf_error(f, caller, "unknown log category '%s'; allowed: logEvents, logStatusWarning, "
                                 "logStatusError", categories && categories[i] ? categories[i] : "(null)"));
    }
    fjf_set_logging(f, loggingOn);
    return fmi2OK;
}

static int hexval(char ch) {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* The path of a file: URI (file:///p, file://localhost/p, file:/p; percent-decoded; /C:/x -> C:/x), malloc'ed;
 * NULL if it is not one. */
static char *uri_path(const char *uri) {
    const char *p;
    if (strncmp(uri, "file://localhost/", 17) == 0) p = uri + 16;
    else if (strncmp(uri, "file:///", 8) == 0) p = uri + 7;
    else if (strncmp(uri, "file:/", 6) == 0 && uri[6] != '/') p = uri + 5;
    else return NULL;
    if (p[0] == '/' && p[1] && p[2] == ':') ++p; /* a Windows drive letter */
    char *out = malloc(strlen(p) + 1);
    if (!out) return NULL;
    size_t k = 0;
    for (size_t i = 0; p[i]; ++i) {
        int hi, lo;
        if (p[i] == '%' && (hi = hexval(p[i + 1])) >= 0 && (lo = hexval(p[i + 2])) >= 0) {
            out[k++] = (char)(hi * 16 + lo);
            i += 2;
        } else {
            out[k++] = p[i];
        }
    }
    out[k] = 0;
    return out;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    static const char *const caller = "fmi2Instantiate";
    if (!functions || !functions->logger) return NULL; /* the standard requires a logger */
    const fjf_logger lg = {log2_, (void (*)(void))functions->logger, functions->componentEnvironment};
    const char *nm = instanceName ? instanceName : "";
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, nm, fmi2Error, "logStatusError",
                          "%s", "fmi2Instantiate: fmuType is not fmi2CoSimulation; this FMU supports Co-Simulation only");
        return NULL;
    }
    if (!fmuResourceLocation) {
        functions->logger(functions->componentEnvironment, nm, fmi2Error, "logStatusError", "%s",
                          "fmi2Instantiate: fmuResourceLocation is NULL; the FMU needs its resources folder");
        return NULL;
    }
    char *dir = uri_path(fmuResourceLocation);
    if (!dir) {
        functions->logger(functions->componentEnvironment, nm, fmi2Error, "logStatusError",
                          "fmi2Instantiate: fmuResourceLocation '%s' is not a file: URI", fmuResourceLocation);
        return NULL;
    }
    fjf_inst *f = fjf_instantiate(caller, instanceName, fmuGUID, dir, &lg, loggingOn);
    free(dir);
    return (fmi2Component)f;
}

void fmi2FreeInstance(fmi2Component c) { fjf_free((fjf_inst *)c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    COMP("fmi2SetupExperiment");
    (void)toleranceDefined, (void)tolerance;
    if (stopTimeDefined && !(stopTime >= startTime))
        return st2(fjf_error(f, caller, "stopTime = %g is before startTime = %g", stopTime, startTime));
    return st2(fjf_setup(f, caller, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    COMP("fmi2EnterInitializationMode");
    return st2(fjf_enter_init(f, caller));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    COMP("fmi2ExitInitializationMode");
    return st2(fjf_exit_init(f, caller));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    COMP("fmi2Terminate");
    return st2(fjf_terminate(f, caller));
}

fmi2Status fmi2Reset(fmi2Component c) {
    COMP("fmi2Reset");
    return st2(fjf_reset(f, caller));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    COMP("fmi2GetReal");
    return st2(fjf_get(f, caller, vr, nvr, value));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    COMP("fmi2SetReal");
    return st2(fjf_set(f, caller, vr, nvr, value));
}

static fmi2Status no_type(fjf_inst *f, const char *caller, const char *type, size_t nvr,
                          const fmi2ValueReference *vr) {
    if (nvr == 0) return fmi2OK;
    return st2(fjf_error(f, caller, "valueReference %u: this FMU has no %s variables (Real only)", vr ? vr[0] : 0u,
                         type));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    COMP("fmi2GetInteger");
    (void)value;
    return no_type(f, caller, "Integer", nvr, vr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    COMP("fmi2GetBoolean");
    (void)value;
    return no_type(f, caller, "Boolean", nvr, vr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    COMP("fmi2GetString");
    (void)value;
    return no_type(f, caller, "String", nvr, vr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    COMP("fmi2SetInteger");
    (void)value;
    return no_type(f, caller, "Integer", nvr, vr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    COMP("fmi2SetBoolean");
    (void)value;
    return no_type(f, caller, "Boolean", nvr, vr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    COMP("fmi2SetString");
    (void)value;
    return no_type(f, caller, "String", nvr, vr);
}

#define UNSUPPORTED(what) return st2(fjf_error(f, caller, "%s is not supported by this FMU", what))

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    COMP("fmi2GetFMUstate");
    (void)FMUstate;
    UNSUPPORTED("getting the FMU state (canGetAndSetFMUstate = false)");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    COMP("fmi2SetFMUstate");
    (void)FMUstate;
    UNSUPPORTED("setting the FMU state (canGetAndSetFMUstate = false)");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    COMP("fmi2FreeFMUstate");
    (void)FMUstate;
    UNSUPPORTED("FMU states (canGetAndSetFMUstate = false)");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    COMP("fmi2SerializedFMUstateSize");
    (void)FMUstate, (void)size;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUstate = false)");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    COMP("fmi2SerializeFMUstate");
    (void)FMUstate, (void)serializedState, (void)size;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUstate = false)");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    COMP("fmi2DeSerializeFMUstate");
    (void)serializedState, (void)size, (void)FMUstate;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUstate = false)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    COMP("fmi2GetDirectionalDerivative");
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    UNSUPPORTED("directional derivatives (providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    COMP("fmi2SetRealInputDerivatives");
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("input derivatives (canInterpolateInputs = false; the torque reference's rates are inputs of their "
                "own, tau_ref_dot_j, tau_ref_ddot_j)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    COMP("fmi2GetRealOutputDerivatives");
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("output derivatives (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    COMP("fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    return st2(fjf_do_step(f, caller, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    COMP("fmi2CancelStep");
    UNSUPPORTED("cancelling a step (steps are synchronous, canRunAsynchronuously = false)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    COMP("fmi2GetStatus");
    if (!value) return st2(fjf_error(f, caller, "value is NULL"));
    if (s != fmi2DoStepStatus) return st2(fjf_error(f, caller, "status kind %d: only fmi2DoStepStatus", (int)s));
    *value = fjf_failed(f) ? fmi2Error : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    COMP("fmi2GetRealStatus");
    if (!value) return st2(fjf_error(f, caller, "value is NULL"));
    if (s != fmi2LastSuccessfulTime)
        return st2(fjf_error(f, caller, "status kind %d: only fmi2LastSuccessfulTime", (int)s));
    *value = fjf_time(f);
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    COMP("fmi2GetIntegerStatus");
    (void)s, (void)value;
    UNSUPPORTED("an integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    COMP("fmi2GetBooleanStatus");
    if (!value) return st2(fjf_error(f, caller, "value is NULL"));
    if (s != fmi2Terminated) return st2(fjf_error(f, caller, "status kind %d: only fmi2Terminated", (int)s));
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    COMP("fmi2GetStringStatus");
    (void)s, (void)value;
    UNSUPPORTED("a string status");
}
