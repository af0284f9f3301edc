/*
 * FMI 2.0 model-exchange wrapper of a ptctrl plant in one mode combination.
 *
 * Written for ptctrl (ptctrl.export.fmu). The equations are CasADi-generated C
 * (<id>_model.c); sizes, start values and function names are in ptctrl_fmu_config.h.
 * Value references: parameters, states, state derivatives, inputs, outputs, each block
 * contiguous in that order, starting at 0.
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "ptctrl_fmu_config.h"

#define NX PTCTRL_NX
#define NU PTCTRL_NU
#define NP PTCTRL_NP
#define NY PTCTRL_NY
#define VR_P 0
#define VR_X (VR_P + NP)
#define VR_DX (VR_X + NX)
#define VR_U (VR_DX + NX)
#define VR_Y (VR_U + NU)
#define VR_END (VR_Y + NY)
#define STATE_MAGIC 0x70746331u /* "ptc1" */

typedef enum {
    PHASE_INSTANTIATED,
    PHASE_INITIALIZATION,
    PHASE_EVENT,
    PHASE_CONTINUOUS,
    PHASE_TERMINATED
} Phase;

typedef struct {
    unsigned magic;
    int phase;
    double time;
    double x[PTCTRL_DIM(NX)];
    double u[PTCTRL_DIM(NU)];
    double p[PTCTRL_DIM(NP)];
} Snapshot;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Boolean logging;
    Phase phase;
    double time;
    double x[PTCTRL_DIM(NX)];
    double u[PTCTRL_DIM(NU)];
    double p[PTCTRL_DIM(NP)];
    double dx[PTCTRL_DIM(NX)];
    double y[PTCTRL_DIM(NY)];
    double seed_x[PTCTRL_DIM(NX)];
    double seed_u[PTCTRL_DIM(NU)];
    double sens_dx[PTCTRL_DIM(NX)];
    double sens_y[PTCTRL_DIM(NY)];
    int dx_valid;
    int y_valid;
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
} Instance;

/* -- helpers ----------------------------------------------------------------------------- */
static void *allocate(const fmi2CallbackFunctions *cb, size_t n, size_t size) {
    if (cb->allocateMemory) return cb->allocateMemory(n ? n : 1, size ? size : 1);
    return calloc(n ? n : 1, size ? size : 1);
}

static void release(const fmi2CallbackFunctions *cb, void *ptr) {
    if (!ptr) return;
    if (cb->freeMemory) cb->freeMemory(ptr);
    else free(ptr);
}

static void say(const Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char text[1024];
    va_list ap;
    if (!c || !c->cb.logger) return;
    if (status == fmi2OK && !c->logging) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, text);
}

#define FAIL(c, ...) (say((c), fmi2Error, "logStatusError", __VA_ARGS__), fmi2Error)

static int check_phase(const Instance *c, const char *fn, unsigned allowed) {
    if (!c) return 0;
    if (allowed & (1u << c->phase)) return 1;
    say(c, fmi2Error, "logStatusError", "%s: not allowed in this state of the FMU", fn);
    return 0;
}

#define P_INST (1u << PHASE_INSTANTIATED)
#define P_INIT (1u << PHASE_INITIALIZATION)
#define P_EVENT (1u << PHASE_EVENT)
#define P_CONT (1u << PHASE_CONTINUOUS)
#define P_TERM (1u << PHASE_TERMINATED)
#define P_RUNNING (P_INIT | P_EVENT | P_CONT)
#define P_ANY (P_INST | P_RUNNING | P_TERM)

static void set_starts(Instance *c) {
    memcpy(c->x, ptctrl_x_start, sizeof c->x);
    memcpy(c->u, ptctrl_u_start, sizeof c->u);
    memcpy(c->p, ptctrl_p_start, sizeof c->p);
    c->time = 0.0;
    c->dx_valid = c->y_valid = 0;
}

static int eval_dx(Instance *c) {
    int i;
    if (c->dx_valid) return 0;
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->res[0] = c->dx;
    if (PTCTRL_ODE(c->arg, c->res, c->iw, c->w, 0)) {
        say(c, fmi2Error, "logStatusError", "evaluating the right-hand side failed");
        return 1;
    }
    for (i = 0; i < NX; ++i) {
        if (!isfinite(c->dx[i])) {
            say(c, fmi2Error, "logStatusError", "der(%s) is not finite (%g) at t = %.17g",
                ptctrl_x_names[i], c->dx[i], c->time);
            return 1;
        }
    }
    c->dx_valid = 1;
    return 0;
}

static int eval_y(Instance *c) {
    if (c->y_valid) return 0;
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->res[0] = c->y;
    if (PTCTRL_OUT(c->arg, c->res, c->iw, c->w, 0)) {
        say(c, fmi2Error, "logStatusError", "evaluating the outputs failed");
        return 1;
    }
    c->y_valid = 1;
    return 0;
}

static void invalidate(Instance *c) { c->dx_valid = c->y_valid = 0; }

static const char *name_of(fmi2ValueReference vr) {
    if (vr < VR_X) return ptctrl_p_names[vr - VR_P];
    if (vr < VR_DX) return ptctrl_x_names[vr - VR_X];
    if (vr < VR_U) return ptctrl_x_names[vr - VR_DX];
    if (vr < VR_Y) return ptctrl_u_names[vr - VR_U];
    if (vr < VR_END) return ptctrl_y_names[vr - VR_Y];
    return "?";
}

/* -- common functions --------------------------------------------------------------------- */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[]) {
    Instance *c = (Instance *)comp;
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    c->logging = loggingOn;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *c;
    casadi_int sz_arg = 0, sz_res = 0, sz_iw = 0, sz_w = 0, a, r, iw, w;
    const char *name = instanceName ? instanceName : PTCTRL_MODEL_IDENTIFIER;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    if (fmuType != fmi2ModelExchange) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "this FMU supports model exchange only");
        return NULL;
    }
    if (fmuGUID && strcmp(fmuGUID, PTCTRL_GUID) != 0) {
        functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                          "GUID mismatch: the binary does not belong to this modelDescription.xml");
        return NULL;
    }
    c = (Instance *)allocate(functions, 1, sizeof(Instance));
    if (!c) return NULL;
    memset(c, 0, sizeof(Instance));
    c->cb = *functions;
    c->logging = loggingOn;
    c->name = (char *)allocate(functions, strlen(name) + 1, 1);
    if (c->name) strcpy(c->name, name);
    PTCTRL_ODE_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    PTCTRL_OUT_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    PTCTRL_FWD_WORK(&a, &r, &iw, &w);
    sz_arg = a > sz_arg ? a : sz_arg; sz_res = r > sz_res ? r : sz_res;
    sz_iw = iw > sz_iw ? iw : sz_iw; sz_w = w > sz_w ? w : sz_w;
    c->arg = (const casadi_real **)allocate(functions, (size_t)sz_arg, sizeof(casadi_real *));
    c->res = (casadi_real **)allocate(functions, (size_t)sz_res, sizeof(casadi_real *));
    c->iw = (casadi_int *)allocate(functions, (size_t)sz_iw, sizeof(casadi_int));
    c->w = (casadi_real *)allocate(functions, (size_t)sz_w, sizeof(casadi_real));
    if (!c->name || !c->arg || !c->res || !c->iw || !c->w) {
        release(functions, c->name);
        release(functions, (void *)c->arg);
        release(functions, c->res);
        release(functions, c->iw);
        release(functions, c->w);
        release(functions, c);
        return NULL;
    }
    set_starts(c);
    c->phase = PHASE_INSTANTIATED;
    say(c, fmi2OK, "logAll", "fmi2Instantiate: %s", PTCTRL_MODEL_IDENTIFIER);
    return (fmi2Component)c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    fmi2CallbackFunctions cb;
    if (!c) return;
    cb = c->cb;
    release(&cb, c->name);
    release(&cb, (void *)c->arg);
    release(&cb, c->res);
    release(&cb, c->iw);
    release(&cb, c->w);
    release(&cb, c);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *c = (Instance *)comp;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!check_phase(c, "fmi2SetupExperiment", P_INST)) return fmi2Error;
    c->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterInitializationMode", P_INST)) return fmi2Error;
    c->phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    int i;
    if (!check_phase(c, "fmi2ExitInitializationMode", P_INIT)) return fmi2Error;
    for (i = 0; i < NP; ++i) {
        if (!isfinite(c->p[i])) return FAIL(c, "parameter %s is not finite", ptctrl_p_names[i]);
    }
    invalidate(c);
    if (eval_dx(c)) return fmi2Error;
    c->phase = PHASE_EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2Terminate", P_RUNNING)) return fmi2Error;
    c->phase = PHASE_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2Reset", P_ANY)) return fmi2Error;
    set_starts(c);
    c->phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[],
                                   size_t nvr, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2GetReal", P_ANY)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return FAIL(c, "fmi2GetReal: null argument");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        if (r < VR_X) value[i] = c->p[r - VR_P];
        else if (r < VR_DX) value[i] = c->x[r - VR_X];
        else if (r < VR_U) {
            if (eval_dx(c)) return fmi2Error;
            value[i] = c->dx[r - VR_DX];
        } else if (r < VR_Y) value[i] = c->u[r - VR_U];
        else if (r < VR_END) {
            if (eval_y(c)) return fmi2Error;
            value[i] = c->y[r - VR_Y];
        } else return FAIL(c, "fmi2GetReal: unknown value reference %u", (unsigned)r);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[],
                                   size_t nvr, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2SetReal", P_INST | P_RUNNING)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return FAIL(c, "fmi2SetReal: null argument");
    for (i = 0; i < nvr; ++i) {
        fmi2ValueReference r = vr[i];
        int early = c->phase == PHASE_INSTANTIATED || c->phase == PHASE_INITIALIZATION;
        if (r < VR_X) {
            if (!early)
                return FAIL(c, "parameter %s is fixed: set it before fmi2ExitInitializationMode",
                            name_of(r));
            c->p[r - VR_P] = value[i];
        } else if (r < VR_DX) {
            if (!early)
                return FAIL(c, "state %s: use fmi2SetContinuousStates after initialization",
                            name_of(r));
            c->x[r - VR_X] = value[i];
        } else if (r < VR_U) {
            return FAIL(c, "der(%s) is calculated and cannot be set", name_of(r));
        } else if (r < VR_Y) {
            c->u[r - VR_U] = value[i];
        } else if (r < VR_END) {
            return FAIL(c, "output %s is calculated and cannot be set", name_of(r));
        } else {
            return FAIL(c, "fmi2SetReal: unknown value reference %u", (unsigned)r);
        }
    }
    invalidate(c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Integer variables");
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Boolean variables");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no String variables");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Integer variables");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component comp, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no Boolean variables");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component comp, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    return nvr == 0 ? fmi2OK : FAIL((Instance *)comp, "this FMU has no String variables");
}

/* -- FMU state ---------------------------------------------------------------------------- */
static void snapshot(const Instance *c, Snapshot *s) {
    memset(s, 0, sizeof *s);
    s->magic = STATE_MAGIC;
    s->phase = (int)c->phase;
    s->time = c->time;
    memcpy(s->x, c->x, sizeof s->x);
    memcpy(s->u, c->u, sizeof s->u);
    memcpy(s->p, c->p, sizeof s->p);
}

static void restore(Instance *c, const Snapshot *s) {
    c->phase = (Phase)s->phase;
    c->time = s->time;
    memcpy(c->x, s->x, sizeof c->x);
    memcpy(c->u, s->u, sizeof c->u);
    memcpy(c->p, s->p, sizeof c->p);
    invalidate(c);
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    Snapshot *s;
    if (!check_phase(c, "fmi2GetFMUstate", P_ANY)) return fmi2Error;
    if (!FMUstate) return FAIL(c, "fmi2GetFMUstate: null argument");
    s = (Snapshot *)*FMUstate;
    if (!s) {
        s = (Snapshot *)allocate(&c->cb, 1, sizeof(Snapshot));
        if (!s) return FAIL(c, "fmi2GetFMUstate: out of memory");
    }
    snapshot(c, s);
    *FMUstate = (fmi2FMUstate)s;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate FMUstate) {
    Instance *c = (Instance *)comp;
    const Snapshot *s = (const Snapshot *)FMUstate;
    if (!check_phase(c, "fmi2SetFMUstate", P_ANY)) return fmi2Error;
    if (!s || s->magic != STATE_MAGIC) return FAIL(c, "fmi2SetFMUstate: not a state of this FMU");
    restore(c, s);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    if (!c) return fmi2Error;
    if (FMUstate && *FMUstate) {
        release(&c->cb, *FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    (void)FMUstate;
    if (!comp || !size) return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    Instance *c = (Instance *)comp;
    if (!c) return fmi2Error;
    if (!FMUstate || !serializedState || size < sizeof(Snapshot))
        return FAIL(c, "fmi2SerializeFMUstate: bad arguments");
    memcpy(serializedState, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp,
                                               const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    Instance *c = (Instance *)comp;
    Snapshot s;
    if (!c) return fmi2Error;
    if (!serializedState || !FMUstate || size != sizeof(Snapshot))
        return FAIL(c, "fmi2DeSerializeFMUstate: wrong size (not a state of this FMU)");
    memcpy(&s, serializedState, sizeof s);
    if (s.magic != STATE_MAGIC) return FAIL(c, "fmi2DeSerializeFMUstate: not a state of this FMU");
    if (!*FMUstate) {
        *FMUstate = (fmi2FMUstate)allocate(&c->cb, 1, sizeof(Snapshot));
        if (!*FMUstate) return FAIL(c, "fmi2DeSerializeFMUstate: out of memory");
    }
    memcpy(*FMUstate, &s, sizeof s);
    return fmi2OK;
}

/* -- directional derivatives (w.r.t. states and inputs) ------------------------------------ */
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (!check_phase(c, "fmi2GetDirectionalDerivative", P_RUNNING)) return fmi2Error;
    memset(c->seed_x, 0, sizeof c->seed_x);
    memset(c->seed_u, 0, sizeof c->seed_u);
    for (i = 0; i < nKnown; ++i) {
        fmi2ValueReference r = vKnown_ref[i];
        if (r >= VR_X && r < VR_DX) c->seed_x[r - VR_X] += dvKnown[i];
        else if (r >= VR_U && r < VR_Y) c->seed_u[r - VR_U] += dvKnown[i];
        else return FAIL(c, "directional derivatives are w.r.t. states and inputs, not %s",
                         name_of(r));
    }
    c->arg[0] = c->x;
    c->arg[1] = c->u;
    c->arg[2] = c->p;
    c->arg[3] = c->seed_x;
    c->arg[4] = c->seed_u;
    c->res[0] = c->sens_dx;
    c->res[1] = c->sens_y;
    if (PTCTRL_FWD(c->arg, c->res, c->iw, c->w, 0))
        return FAIL(c, "evaluating the directional derivative failed");
    for (i = 0; i < nUnknown; ++i) {
        fmi2ValueReference r = vUnknown_ref[i];
        if (r < VR_X) dvUnknown[i] = 0.0;
        else if (r < VR_DX) dvUnknown[i] = c->seed_x[r - VR_X];
        else if (r < VR_U) dvUnknown[i] = c->sens_dx[r - VR_DX];
        else if (r < VR_Y) dvUnknown[i] = c->seed_u[r - VR_U];
        else if (r < VR_END) dvUnknown[i] = c->sens_y[r - VR_Y];
        else return FAIL(c, "fmi2GetDirectionalDerivative: unknown value reference %u",
                         (unsigned)r);
    }
    return fmi2OK;
}

/* -- model exchange --------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterEventMode", P_EVENT | P_CONT)) return fmi2Error;
    c->phase = PHASE_EVENT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2NewDiscreteStates", P_EVENT)) return fmi2Error;
    if (!info) return FAIL(c, "fmi2NewDiscreteStates: null argument");
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2EnterContinuousTimeMode", P_EVENT)) return fmi2Error;
    c->phase = PHASE_CONTINUOUS;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp,
                                                   fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi2Boolean *enterEventMode,
                                                   fmi2Boolean *terminateSimulation) {
    Instance *c = (Instance *)comp;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!check_phase(c, "fmi2CompletedIntegratorStep", P_CONT)) return fmi2Error;
    if (enterEventMode) *enterEventMode = fmi2False;
    if (terminateSimulation) *terminateSimulation = fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real time) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2SetTime", P_INST | P_RUNNING)) return fmi2Error;
    c->time = time; /* the exported ODE does not depend on time explicitly */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[],
                                               size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2SetContinuousStates", P_EVENT | P_CONT)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2SetContinuousStates: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (nx) memcpy(c->x, x, nx * sizeof(double));
    invalidate(c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real derivatives[],
                                          size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetDerivatives", P_RUNNING | P_TERM)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetDerivatives: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (eval_dx(c)) return fmi2Error;
    if (nx) memcpy(derivatives, c->dx, nx * sizeof(double));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real eventIndicators[],
                                              size_t ni) {
    Instance *c = (Instance *)comp;
    (void)eventIndicators;
    if (!check_phase(c, "fmi2GetEventIndicators", P_RUNNING | P_TERM)) return fmi2Error;
    if (ni != 0) return FAIL(c, "fmi2GetEventIndicators: this FMU has no event indicators");
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetContinuousStates", P_RUNNING | P_TERM)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetContinuousStates: nx = %u, expected %d",
                                      (unsigned)nx, NX);
    if (nx) memcpy(x, c->x, nx * sizeof(double));
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp,
                                                         fmi2Real x_nominal[], size_t nx) {
    Instance *c = (Instance *)comp;
    if (!check_phase(c, "fmi2GetNominalsOfContinuousStates", P_ANY)) return fmi2Error;
    if (nx != (size_t)NX) return FAIL(c, "fmi2GetNominalsOfContinuousStates: nx = %u, "
                                      "expected %d", (unsigned)nx, NX);
    if (nx) memcpy(x_nominal, ptctrl_x_nominal, nx * sizeof(double));
    return fmi2OK;
}
