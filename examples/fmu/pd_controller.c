/* The packaged PD pitch controller (blade_rig_sim.ros.controller) as an FMI 2.0 co-simulation
 * FMU, in C against the FMI headers fmpy ships (fmpy/c-code/fmi2Functions.h).
 *
 *   theta_cmd = theta_law + clip(-(kp phi + kd phi'), +-limit)   from start_time_s on,
 *   slew-limited to slew_radps between two steps.
 *
 * doStep computes the command from the inputs set before it (the state it answers).
 * Built by tests/fmus.py:  gcc -shared -fPIC -O2 -I<fmpy>/c-code pd_controller.c
 * With -DCRASH_AT_S=x a doStep at t >= x dereferences NULL; with -DHANG_AT_S=x it never
 * returns: the rig's tests of a controller FMU that misbehaves.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_T, VR_PHI, VR_PHI_DOT, VR_THETA_LAW, VR_THETA_CMD,
       VR_KP, VR_KD, VR_LIMIT, VR_SLEW, VR_START, N_VARS };

typedef struct {
    fmi2Real v[N_VARS];
    fmi2Real last_t;
    int has_last;
} Instance;

static const fmi2Real START[N_VARS] = {0, 0, 0, 0, 0, 0.0, 0.0025, 0.087266462599716477, 50.0, 0.0};

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)name; (void)guid; (void)res; (void)cb; (void)vis; (void)log;
    if (type != fmi2CoSimulation) return NULL;
    Instance *x = calloc(1, sizeof(Instance));
    if (x) memcpy(x->v, START, sizeof START);
    return x;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real t0,
                               fmi2Boolean stop, fmi2Real t1) {
    (void)c; (void)tol; (void)t; (void)t0; (void)stop; (void)t1; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *x = c; memcpy(x->v, START, sizeof START); x->has_last = 0; return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *x = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return fmi2Error;
        v[i] = x->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance *x = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS || vr[i] == VR_THETA_CMD) return fmi2Error;
        x->v[vr[i]] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t0, fmi2Real h, fmi2Boolean no_prior) {
    (void)t0; (void)h; (void)no_prior;
    Instance *x = c;
    fmi2Real *v = x->v, t = v[VR_T];
#ifdef CRASH_AT_S
    if (t >= CRASH_AT_S) *(volatile int *)0 = 0;
#endif
#ifdef HANG_AT_S
    if (t >= HANG_AT_S) for (volatile int spin = 1; spin;) {}
#endif
    fmi2Real cmd = v[VR_THETA_LAW];
    if (t >= v[VR_START]) {
        fmi2Real fb = -(v[VR_KP] * v[VR_PHI] + v[VR_KD] * v[VR_PHI_DOT]);
        cmd += fmax(-v[VR_LIMIT], fmin(v[VR_LIMIT], fb));
    }
    if (x->has_last && t > x->last_t) {
        fmi2Real step = v[VR_SLEW] * (t - x->last_t), last = v[VR_THETA_CMD];
        cmd = fmax(last - step, fmin(last + step, cmd));
    }
    v[VR_THETA_CMD] = cmd;
    x->last_t = t;
    x->has_last = 1;
    return fmi2OK;
}

/* What a co-simulation FMU must export and this one does not do. */
#define REFUSE(...) { return fmi2Error; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) REFUSE()
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) REFUSE()
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) REFUSE()
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) REFUSE()
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) REFUSE()
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) REFUSE()
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) REFUSE()
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) REFUSE()
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) REFUSE()
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s) REFUSE()
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) REFUSE()
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[]) REFUSE()
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) REFUSE()
fmi2Status fmi2CancelStep(fmi2Component c) REFUSE()
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) REFUSE()
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) REFUSE()
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) REFUSE()
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) REFUSE()
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) REFUSE()
