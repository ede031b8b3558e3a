/* FMI 3.0 Co-Simulation on the version-independent wrapper (fj_fmu.h; docs/fmi.md). Every function of the standard
 * is defined; those of Model Exchange, Scheduled Execution, clocks, event mode, FMU states and derivatives answer
 * fmi3Error with a message (the modelDescription.xml declares none of these capabilities). Only Float64 variables
 * exist: the other getters and setters accept zero value references and refuse any other. */
#include "fmi3Functions.h"
#include "fj_fmu.h"

#include <string.h>

#define INST(fn)                                                                                                    \
    fjf_inst *f = (fjf_inst *)instance;                                                                             \
    static const char *const caller = fn;                                                                           \
    if (!f) return fmi3Error;                                                                                       \
    (void)caller

static void log3(const fjf_logger *lg, const char *instance, int status, const char *category, const char *message) {
    (void)instance;
    const fmi3LogMessageCallback cb = (fmi3LogMessageCallback)lg->cb;
    cb((fmi3InstanceEnvironment)lg->env, (fmi3Status)status, category, message);
}

static fmi3Status st3(fjf_status s) { return (fmi3Status)s; }

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INST("fmi3SetDebugLogging");
    static const char *const known[] = {"logEvents", "logStatusWarning", "logStatusError"};
    for (size_t i = 0; i < nCategories; ++i) {
        int ok = categories && categories[i];
        if (ok) {
            ok = 0;
            for (size_t k = 0; k < sizeof known / sizeof known[0]; ++k) ok |= strcmp(categories[i], known[k]) == 0;
        }
        if (!ok)
            return st3(fjf_error(f, caller, "unknown log category '%s'; allowed: logEvents, logStatusWarning, "
                                 "logStatusError", categories && categories[i] ? categories[i] : "(null)"));
    }
    fjf_set_logging(f, loggingOn);
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    static const char *const caller = "fmi3InstantiateCoSimulation";
    fjf_logger lg = {log3, (void (*)(void))logMessage, instanceEnvironment};
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       eventModeUsed ? "fmi3InstantiateCoSimulation: eventModeUsed = true, but the FMU has no event "
                                       "mode (hasEventMode = false)"
                                     : "fmi3InstantiateCoSimulation: intermediate variables are not supported");
        return NULL;
    }
    return (fmi3Instance)fjf_instantiate(caller, instanceName, instantiationToken, resourcePath, &lg, loggingOn);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { fjf_free((fjf_inst *)instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INST("fmi3EnterInitializationMode");
    (void)toleranceDefined, (void)tolerance;
    if (stopTimeDefined && !(stopTime >= startTime))
        return st3(fjf_error(f, caller, "stopTime = %g is before startTime = %g", stopTime, startTime));
    const fjf_status s = fjf_setup(f, caller, startTime);
    if (s != FJF_OK) return st3(s);
    return st3(fjf_enter_init(f, caller));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INST("fmi3ExitInitializationMode");
    return st3(fjf_exit_init(f, caller));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    INST("fmi3EnterEventMode");
    return st3(fjf_error(f, caller, "the FMU has no event mode (hasEventMode = false)"));
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INST("fmi3Terminate");
    return st3(fjf_terminate(f, caller));
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INST("fmi3Reset");
    return st3(fjf_reset(f, caller));
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    INST("fmi3GetFloat64");
    if (nValues != nValueReferences)
        return st3(fjf_error(f, caller, "nValues = %zu for %zu value references; every variable is a scalar",
                             nValues, nValueReferences));
    return st3(fjf_get(f, caller, valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    INST("fmi3SetFloat64");
    if (nValues != nValueReferences)
        return st3(fjf_error(f, caller, "nValues = %zu for %zu value references; every variable is a scalar",
                             nValues, nValueReferences));
    return st3(fjf_set(f, caller, valueReferences, nValueReferences, values));
}

/* getters and setters of the types this FMU has no variable of */
static fmi3Status no_type(fjf_inst *f, const char *caller, const char *type, size_t nvr,
                          const fmi3ValueReference *vr) {
    if (nvr == 0) return fmi3OK;
    return st3(fjf_error(f, caller, "valueReference %u: this FMU has no %s variables (Float64 only)",
                         vr ? vr[0] : 0u, type));
}

#define NO_TYPE(Name, CType, TypeName)                                                                              \
    fmi3Status fmi3Get##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],                     \
                             size_t nValueReferences, CType values[], size_t nValues) {                             \
        INST("fmi3Get" #Name);                                                                                      \
        (void)values, (void)nValues;                                                                                \
        return no_type(f, caller, TypeName, nValueReferences, valueReferences);                                     \
    }                                                                                                               \
    fmi3Status fmi3Set##Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],                     \
                             size_t nValueReferences, const CType values[], size_t nValues) {                       \
        INST("fmi3Set" #Name);                                                                                      \
        (void)values, (void)nValues;                                                                                \
        return no_type(f, caller, TypeName, nValueReferences, valueReferences);                                     \
    }

NO_TYPE(Float32, fmi3Float32, "Float32")
NO_TYPE(Int8, fmi3Int8, "Int8")
NO_TYPE(UInt8, fmi3UInt8, "UInt8")
NO_TYPE(Int16, fmi3Int16, "Int16")
NO_TYPE(UInt16, fmi3UInt16, "UInt16")
NO_TYPE(Int32, fmi3Int32, "Int32")
NO_TYPE(UInt32, fmi3UInt32, "UInt32")
NO_TYPE(Int64, fmi3Int64, "Int64")
NO_TYPE(UInt64, fmi3UInt64, "UInt64")
NO_TYPE(Boolean, fmi3Boolean, "Boolean")
NO_TYPE(String, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    INST("fmi3GetBinary");
    (void)valueSizes, (void)values, (void)nValues;
    return no_type(f, caller, "Binary", nValueReferences, valueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    INST("fmi3SetBinary");
    (void)valueSizes, (void)values, (void)nValues;
    return no_type(f, caller, "Binary", nValueReferences, valueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    INST("fmi3GetClock");
    (void)values;
    return no_type(f, caller, "Clock", nValueReferences, valueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    INST("fmi3SetClock");
    (void)values;
    return no_type(f, caller, "Clock", nValueReferences, valueReferences);
}

/* what this FMU does not offer */
#define UNSUPPORTED(what) return st3(fjf_error(f, caller, "%s is not supported by this FMU", what))

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    INST("fmi3GetNumberOfVariableDependencies");
    (void)valueReference, (void)nDependencies;
    UNSUPPORTED("run-time dependency information (see ModelStructure in modelDescription.xml)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    INST("fmi3GetVariableDependencies");
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED("run-time dependency information (see ModelStructure in modelDescription.xml)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INST("fmi3GetFMUState");
    (void)FMUState;
    UNSUPPORTED("getting the FMU state (canGetAndSetFMUState = false)");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INST("fmi3SetFMUState");
    (void)FMUState;
    UNSUPPORTED("setting the FMU state (canGetAndSetFMUState = false)");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INST("fmi3FreeFMUState");
    (void)FMUState;
    UNSUPPORTED("FMU states (canGetAndSetFMUState = false)");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INST("fmi3SerializedFMUStateSize");
    (void)FMUState, (void)size;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUState = false)");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    INST("fmi3SerializeFMUState");
    (void)FMUState, (void)serializedState, (void)size;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUState = false)");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    INST("fmi3DeserializeFMUState");
    (void)serializedState, (void)size, (void)FMUState;
    UNSUPPORTED("serializing the FMU state (canSerializeFMUState = false)");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    INST("fmi3GetDirectionalDerivative");
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("directional derivatives (providesDirectionalDerivatives = false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    INST("fmi3GetAdjointDerivative");
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED("adjoint derivatives (providesAdjointDerivatives = false)");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    INST("fmi3EnterConfigurationMode");
    UNSUPPORTED("Configuration Mode (the FMU has no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    INST("fmi3ExitConfigurationMode");
    UNSUPPORTED("Configuration Mode (the FMU has no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    INST("fmi3GetIntervalDecimal");
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    INST("fmi3GetIntervalFraction");
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    INST("fmi3GetShiftDecimal");
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    INST("fmi3GetShiftFraction");
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    INST("fmi3SetIntervalDecimal");
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    INST("fmi3SetIntervalFraction");
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    INST("fmi3SetShiftDecimal");
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    INST("fmi3SetShiftFraction");
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    UNSUPPORTED("clocks");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    INST("fmi3EvaluateDiscreteStates");
    UNSUPPORTED("event mode");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    INST("fmi3UpdateDiscreteStates");
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED("event mode");
}

#define ME_ONLY(fn)                                                                                                 \
    INST(fn);                                                                                                       \
    UNSUPPORTED("Model Exchange")

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { ME_ONLY("fmi3EnterContinuousTimeMode"); }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    ME_ONLY("fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    ME_ONLY("fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    ME_ONLY("fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    ME_ONLY("fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    ME_ONLY("fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    ME_ONLY("fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    ME_ONLY("fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    ME_ONLY("fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    ME_ONLY("fmi3GetNumberOfContinuousStates");
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    INST("fmi3EnterStepMode");
    UNSUPPORTED("event mode (Step Mode follows fmi3ExitInitializationMode directly)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    INST("fmi3GetOutputDerivatives");
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED("output derivatives (maxOutputDerivativeOrder = 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    INST("fmi3DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return st3(fjf_error(f, caller, "an output argument (eventHandlingNeeded, terminateSimulation, earlyReturn "
                             "or lastSuccessfulTime) is NULL"));
    const fjf_status s = fjf_do_step(f, caller, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = fjf_time(f);
    return st3(s);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    INST("fmi3ActivateModelPartition");
    (void)clockReference, (void)activationTime;
    UNSUPPORTED("Scheduled Execution");
}
