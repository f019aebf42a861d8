/* The FMU's binary: a thin FMI 2.0 front over pythonfmu's export library.

   The front is what a host loads (binaries/linux64/<modelIdentifier>.so). It
   - starts or finds the Python runtime (python_runtime.c) and then loads pythonfmu's own binary
     (pythonfmu-export.so beside it, RTLD_LOCAL);
   - guards every FMI function with the mask of the FMI 2.0 co-simulation states it may be called in, as the
     Modelica Reference-FMUs do: a call in another state returns fmi2Error with a log message naming the
     function and the state;
   - checks every value reference against the FMU's variable table (model.h, generated at build time from
     the FMU's own modelDescription.xml): unknown, or of another type, or not settable in the present state
     (outputs, fixed parameters after initialisation) gives fmi2Error and nothing is forwarded or written;
   - forwards the valid calls, with no allocation on the way;
   - answers the co-simulation step's fmi2SetReal of inputs and fmi2GetReal of outputs from a buffer it shares
     with the Python slave, so that a step enters Python once, in fmi2DoStep (section "the shared values").

   Status rules: a call that returns fmi2Error puts the instance in state Error (FMI 2.0: the simulation
   cannot go on; getters, fmi2Reset, fmi2SetFMUstate, fmi2FreeInstance stay allowed). fmi2Fatal puts it in
   state Fatal: every later call returns fmi2Fatal and nothing reaches pythonfmu again, not even
   fmi2FreeInstance (pythonfmu has released the instance's Python objects by then). fmi2Discard from
   fmi2DoStep leaves the instance in StepComplete, as in the Reference-FMUs. fmi2ExitInitializationMode returns
   fmi2Error when the model logged an fmi2Error message during the call (pythonfmu itself can only return OK or
   Fatal there). fmi2FreeInstance ignores an instance it does not know, so a repeated call is harmless.

   Logging: pythonfmu always logs to the front; messages of status Error and Fatal, and the front's own, always
   reach the host's logger; the others only with logging on and, if categories were set, in one of them.
   Each message is passed as the logger's format with no arguments, its '%' signs doubled. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "python_runtime.h"

/* --- the variable table --------------------------------------------------------------------------------- */
enum VariableType { NOT_A_VARIABLE, REAL, INTEGER, BOOLEAN, STRING };
enum Causality { PARAMETER, CALCULATED_PARAMETER, INPUT, OUTPUT, LOCAL, INDEPENDENT };
enum Variability { CONSTANT, FIXED, TUNABLE, DISCRETE, CONTINUOUS };
enum Initial { NO_INITIAL, EXACT, APPROX, CALCULATED };

typedef struct {
    unsigned char type, causality, variability, initial;
    const char *name;
} Variable;

#include "model.h" /* MODEL_IDENTIFIER, MIN_PYTHON, N_VARIABLES, VARIABLES[] */

static const char *const TYPE_NAMES[] = {"no variable", "a Real", "an Integer", "a Boolean", "a String"};
static const char *const CAUSALITY_NAMES[] = {"a parameter", "a calculated parameter", "an input", "an output",
                                              "a local variable", "the independent variable"};
static const char *const VARIABILITY_NAMES[] = {"constant", "fixed", "tunable", "discrete", "continuous"};

/* --- states ------------------------------------------------------------------------------------------------ */
enum State {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    STEP_COMPLETE = 1 << 2,
    TERMINATED = 1 << 3,
    ERROR = 1 << 4,
    FATAL = 1 << 5,
};

#define ANY_STATE (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR)
#define MASK_SetDebugLogging ANY_STATE
#define MASK_SetupExperiment INSTANTIATED
#define MASK_EnterInitializationMode INSTANTIATED
#define MASK_ExitInitializationMode INITIALIZATION_MODE
#define MASK_Terminate STEP_COMPLETE
#define MASK_Reset ANY_STATE
#define MASK_Get (INITIALIZATION_MODE | STEP_COMPLETE | TERMINATED | ERROR)
#define MASK_Set (INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE)
#define MASK_FMUstate ANY_STATE
#define MASK_DoStep STEP_COMPLETE
#define MASK_GetStatus (STEP_COMPLETE | TERMINATED)

static const char *state_name(int state) {
    switch (state) {
    case INSTANTIATED: return "Instantiated";
    case INITIALIZATION_MODE: return "InitializationMode";
    case STEP_COMPLETE: return "StepComplete";
    case TERMINATED: return "Terminated";
    case ERROR: return "Error";
    default: return "Fatal";
    }
}

/* The states in which a variable may be set (FMI 2.0, section 4.2.4). */
static int settable_in(const Variable *v) {
    if (v->causality == INPUT) {
        return INSTANTIATED | INITIALIZATION_MODE | STEP_COMPLETE;
    }
    if (v->causality != PARAMETER || v->variability == CONSTANT) {
        return 0;
    }
    int states = v->initial == EXACT ? INSTANTIATED | INITIALIZATION_MODE : v->initial == APPROX ? INSTANTIATED : 0;
    return v->variability == TUNABLE ? states | STEP_COMPLETE : states;
}

/* --- pythonfmu's export library ---------------------------------------------------------------------------- */
typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
    fmi2GetRealTYPE *GetReal;
    fmi2GetIntegerTYPE *GetInteger;
    fmi2GetBooleanTYPE *GetBoolean;
    fmi2GetStringTYPE *GetString;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2SetStringTYPE *SetString;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2DoStepTYPE *DoStep;
    fmi2GetStatusTYPE *GetStatus;
    fmi2GetRealStatusTYPE *GetRealStatus;
    fmi2GetIntegerStatusTYPE *GetIntegerStatus;
    fmi2GetBooleanStatusTYPE *GetBooleanStatus;
    fmi2GetStringStatusTYPE *GetStringStatus;
} Inner;

static Inner inner;
static int inner_loaded;
static void *inner_handle;                 /* pythonfmu's library, unloaded with the front */
static void (*release_python_state)(void); /* pythonfmu's finalizePythonInterpreter */

/* At exit, pythonfmu's library destroys its static std::shared_ptr<PyState> and then, from its own
   destructor function, assigns nullptr to the destroyed pointer: a second release of freed memory (the
   "free(): corrupted unsorted chunks" abort at exit). Releasing it first, through pythonfmu's own
   finalizePythonInterpreter, leaves both with an empty pointer. Registered after pythonfmu's library is
   loaded, this runs before its static destructors (at exit, or when a host unloads the front). With Python
   started by the front or the host, the PyState never finalises Python. Then pythonfmu's library is unloaded
   too: a host that unloads the front (fmpy does at fmi2FreeInstance) and loads the FMU again from another
   folder would otherwise keep every copy mapped. Its instances are all freed by then (the host freed them
   before unloading), and the Python objects it made hold no pointer into it (its log goes through a queue). */
static void release_inner_state(void) {
    release_python_state();
    if (inner_handle != NULL) {
        dlclose(inner_handle);
        inner_handle = NULL;
        inner_loaded = 0;
    }
}
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;

#define INNER_LIBRARY "pythonfmu-export.so"
#define PROBE_SCRIPT "../../resources/find_python.py"

/* The folder of this binary, with a trailing slash. */
static int own_folder(char *folder, size_t size) {
    Dl_info info;
    if (!dladdr((void *)&own_folder, &info) || info.dli_fname == NULL) {
        return 0;
    }
    snprintf(folder, size, "%s", info.dli_fname);
    char *slash = strrchr(folder, '/');
    if (slash == NULL) {
        return 0;
    }
    slash[1] = '\0';
    return 1;
}

/* The GUID of this FMU, from resources/fmu_guid.txt beside binaries/ (the build writes the modelDescription's
   GUID there: it is derived from the FMU's content, this binary included, so it cannot be compiled in, and
   hosts need not extract modelDescription.xml). */
static int own_guid(const char *folder, char *guid, size_t size) {
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s../../resources/fmu_guid.txt", folder);
    FILE *file = fopen(path, "rb");
    if (file == NULL) {
        return 0;
    }
    size_t got = fread(guid, 1, size - 1, file);
    fclose(file);
    guid[got] = '\0';
    return got > 0 && got < size - 1;
}

static int load_inner(const char *folder, char *why, size_t size) {
    if (inner_loaded) {
        return 1;
    }
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s%s", folder, INNER_LIBRARY);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (handle == NULL) {
        snprintf(why, size, "cannot load %s: %s", path, dlerror());
        return 0;
    }
    Inner found;
    int complete = 1;
#define LOAD(name)                                                                                            \
    found.name = (fmi2##name##TYPE *)dlsym(handle, "fmi2" #name);                                            \
    complete = complete && found.name != NULL;
    LOAD(Instantiate) LOAD(FreeInstance) LOAD(SetupExperiment) LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode) LOAD(Terminate) LOAD(Reset) LOAD(GetReal) LOAD(GetInteger) LOAD(GetBoolean)
    LOAD(GetString) LOAD(SetReal) LOAD(SetInteger) LOAD(SetBoolean) LOAD(SetString) LOAD(GetFMUstate)
    LOAD(SetFMUstate) LOAD(FreeFMUstate) LOAD(SerializedFMUstateSize) LOAD(SerializeFMUstate)
    LOAD(DeSerializeFMUstate) LOAD(DoStep) LOAD(GetStatus) LOAD(GetRealStatus) LOAD(GetIntegerStatus)
    LOAD(GetBooleanStatus) LOAD(GetStringStatus)
#undef LOAD
    release_python_state = (void (*)(void))dlsym(handle, "finalizePythonInterpreter");
    if (!complete || release_python_state == NULL) {
        snprintf(why, size, "%s lacks FMI 2.0 functions or finalizePythonInterpreter", path);
        dlclose(handle);
        return 0;
    }
    if (atexit(release_inner_state) != 0) {
        snprintf(why, size, "cannot register the release of pythonfmu's state at exit");
        dlclose(handle);
        return 0;
    }
    inner = found;
    inner_handle = handle;
    inner_loaded = 1;
    return 1;
}

/* --- instances ------------------------------------------------------------------------------------------------ */
typedef struct Instance {
    struct Instance *next;        /* the list of live instances */
    int state;
    fmi2Status logged;            /* the highest status pythonfmu logged since it was last reset */
    fmi2Boolean logging_on;
    size_t n_categories;
    char **categories;
    char *name;
    fmi2CallbackFunctions host;   /* the host's callbacks */
    fmi2CallbackFunctions relay;  /* what pythonfmu gets: inner_logger, with this instance as environment */
    fmi2Component inner;
    double *shared;               /* the values shared with the Python slave (SHARED_HEADER + inputs + outputs) */
    int sharing;                  /* the slave took the buffer: its input slots mirror the slave's inputs */
    int outputs_fresh;            /* the output slots are the slave's outputs (set by a doStep, until a change) */
} Instance;

static Instance *live;

/* Pass text to a logger as its format, with no arguments (hosts that do not format, such as fmpy's, then
   see the text itself): each '%' doubled, so that hosts that do format print it as it is. */
static void log_text(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment, fmi2String name,
                     fmi2Status status, const char *category, const char *text) {
    if (strchr(text, '%') == NULL) {
        logger(environment, name, status, category, text);
        return;
    }
    char *escaped = malloc(2 * strlen(text) + 1);
    if (escaped == NULL) {
        logger(environment, name, status, category, "(a message with '%%' signs; out of memory to escape them)");
        return;
    }
    char *to = escaped;
    for (const char *from = text; *from != '\0'; from++) {
        *to++ = *from;
        if (*from == '%') {
            *to++ = '%';
        }
    }
    *to = '\0';
    logger(environment, name, status, category, escaped);
    free(escaped);
}

static void send(const Instance *in, fmi2Status status, const char *category, const char *text) {
    if (in->host.logger != NULL) {
        log_text(in->host.logger, in->host.componentEnvironment, in->name, status, category, text);
    }
}

static int wanted(const Instance *in, fmi2Status status, const char *category) {
    if (status >= fmi2Error) {
        return 1;
    }
    if (!in->logging_on) {
        return 0;
    }
    if (in->n_categories == 0) {
        return 1;
    }
    for (size_t i = 0; i < in->n_categories; i++) {
        if (strcmp(in->categories[i], category) == 0) {
            return 1;
        }
    }
    return 0;
}

/* pythonfmu's logger: it passes each message as the format, with no arguments, so it is taken as text. */
static void inner_logger(fmi2ComponentEnvironment environment, fmi2String instance_name, fmi2Status status,
                         fmi2String category, fmi2String message, ...) {
    (void)instance_name;
    Instance *in = (Instance *)environment;
    if (status > in->logged) {
        in->logged = status;
    }
    const char *text_category = category != NULL ? category : "logAll";
    if (wanted(in, status, text_category)) {
        send(in, status, text_category, message != NULL ? message : "");
    }
}

__attribute__((format(printf, 2, 3))) static fmi2Status fail(Instance *in, const char *format, ...) {
    char text[1024];
    va_list arguments;
    va_start(arguments, format);
    vsnprintf(text, sizeof text, format, arguments);
    va_end(arguments);
    send(in, fmi2Error, "logStatusError", text);
    in->state = ERROR;
    return fmi2Error;
}

static fmi2Status illegal(Instance *in, const char *function) {
    return fail(in, "%s: not allowed in state %s", function, state_name(in->state));
}

/* The instance's new state after pythonfmu returned status. */
static fmi2Status settle(Instance *in, fmi2Status status) {
    if (status == fmi2Fatal) {
        in->state = FATAL;
    } else if (status == fmi2Error) {
        in->state = ERROR;
    }
    return status;
}

#define BEGIN(function, mask)                                                                                 \
    Instance *in = (Instance *)c;                                                                             \
    if (in == NULL) {                                                                                         \
        return fmi2Error;                                                                                     \
    }                                                                                                         \
    if (in->state == FATAL) {                                                                                 \
        return fmi2Fatal;                                                                                     \
    }                                                                                                         \
    if (!(in->state & (mask))) {                                                                              \
        return illegal(in, function);                                                                         \
    }

static fmi2Status check_references(Instance *in, const char *function, int type, int setting,
                                   const fmi2ValueReference vr[], size_t nvr, const void *values) {
    if (nvr == 0) {
        return fmi2OK;
    }
    if (vr == NULL || values == NULL) {
        return fail(in, "%s: %s is NULL", function, vr == NULL ? "vr[]" : "value[]");
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARIABLES || VARIABLES[vr[i]].type == NOT_A_VARIABLE) {
            return fail(in, "%s: value reference %u is not a variable of %s", function, vr[i], MODEL_IDENTIFIER);
        }
        const Variable *v = &VARIABLES[vr[i]];
        if (v->type != type) {
            return fail(in, "%s: %s (value reference %u) is %s, not %s", function, v->name, vr[i],
                        TYPE_NAMES[v->type], TYPE_NAMES[type]);
        }
        if (setting && !(settable_in(v) & in->state)) {
            return fail(in, "%s: %s (value reference %u) is %s, %s: it cannot be set in state %s", function,
                        v->name, vr[i], CAUSALITY_NAMES[v->causality], VARIABILITY_NAMES[v->variability],
                        state_name(in->state));
        }
    }
    return fmi2OK;
}

/* --- the shared values ---------------------------------------------------------------------------------------- */
/* pythonfmu makes every fmi2GetReal and fmi2SetReal a Python call of its own (1.5-2.5 us each, timed alone).
   A co-simulation step is: set the inputs, doStep, get the outputs. With this buffer it enters Python once, in
   fmi2DoStep; the values are the same doubles either way.

   - Handshake: after fmi2Instantiate, and after fmi2Reset (pythonfmu then makes a new Python slave), the front
     calls pythonfmu's fmi2SetReal with the reserved references SHARE_VR, SHARE_VR + 1, SHARE_VR + 2 (no variable
     has them) and the values (buffer address, number of Real inputs, number of Real outputs). The slave
     (fmu_plant/fmi/slave_base.py) acknowledges by writing SHARE_ACK into the header; without it the front forwards
     every call as before.
   - Layout, in doubles: the header [inputs newer, outputs written], the Real inputs in value reference order,
     the Real outputs in value reference order.
   - The input slots always hold the slave's input values, or newer ones. In StepComplete an fmi2SetReal of
     inputs only writes them there and flags them newer, with no Python call; the slave takes them at the start
     of its next doStep. Every other call into pythonfmu hands newer inputs over first (one fmi2SetReal). A
     forwarded fmi2SetReal copies its inputs into the slots, and after a call that gives the slave inputs of its
     own (instantiation, fmi2Reset, fmi2SetFMUstate) the front reads them back.
   - The slave writes its outputs into the output slots at the end of each doStep that succeeds, and flags
     them written. From then until the next call into pythonfmu that may change the slave (a setter, a state
     change, fmi2SetFMUstate), fmi2GetReal of outputs and inputs is answered from the buffer. */
#define SHARE_VR 0x7FFFFF00u /* pythonfmu passes references to Python as C ints */
#define SHARE_ACK (-1.0)
enum { NEWER_INPUTS, OUTPUTS_WRITTEN, SHARED_HEADER };

static long slot_of[N_VARIABLES]; /* the buffer index of a Real input or output, else -1 */
static fmi2ValueReference input_refs[N_VARIABLES];
static size_t n_inputs, n_outputs;
static pthread_once_t slots_found = PTHREAD_ONCE_INIT;

static void find_slots(void) {
    size_t next = SHARED_HEADER;
    for (int pass = INPUT; pass <= OUTPUT; pass++) { /* INPUT, then OUTPUT: the enum's order */
        for (fmi2ValueReference vr = 0; vr < N_VARIABLES; vr++) {
            if (pass == INPUT) {
                slot_of[vr] = -1;
            }
            if (VARIABLES[vr].type == REAL && VARIABLES[vr].causality == pass) {
                slot_of[vr] = (long)next++;
                if (pass == INPUT) {
                    input_refs[n_inputs++] = vr;
                } else {
                    n_outputs++;
                }
            }
        }
    }
}

/* Read the slave's inputs into their slots (it has them anew); on failure stop sharing. */
static void pull_inputs(Instance *in) {
    if (!in->sharing) {
        return;
    }
    in->shared[NEWER_INPUTS] = 0.0;
    if (n_inputs > 0 && inner.GetReal(in->inner, input_refs, n_inputs, in->shared + SHARED_HEADER) != fmi2OK) {
        in->sharing = 0;
    }
}

/* Offer the buffer to the (new) Python slave; the status of pythonfmu's fmi2SetReal (OK when not offered). */
static fmi2Status share(Instance *in) {
    in->sharing = 0;
    in->outputs_fresh = 0;
    pthread_once(&slots_found, find_slots);
    if (in->shared == NULL && (in->shared = calloc(SHARED_HEADER + n_inputs + n_outputs, sizeof(double))) == NULL) {
        return fmi2OK; /* out of memory: every call is forwarded */
    }
    uintptr_t address = (uintptr_t)in->shared;
    if ((uintptr_t)(double)address != address) {
        return fmi2OK; /* not exact as a double (never on 64-bit Linux, whose addresses have 47 bits) */
    }
    const fmi2ValueReference refs[3] = {SHARE_VR, SHARE_VR + 1, SHARE_VR + 2};
    const fmi2Real values[3] = {(double)address, (double)n_inputs, (double)n_outputs};
    in->shared[OUTPUTS_WRITTEN] = 0.0;
    fmi2Status status = inner.SetReal(in->inner, refs, 3, values);
    if (status == fmi2OK && in->shared[OUTPUTS_WRITTEN] == SHARE_ACK) {
        in->shared[OUTPUTS_WRITTEN] = 0.0;
        in->sharing = 1;
        pull_inputs(in);
    }
    return status;
}

/* Before a call into pythonfmu other than fmi2DoStep: hand newer inputs over; a call that may change the
   slave (changes != 0) also ends the answers from the output slots. */
static fmi2Status before_forward(Instance *in, int changes) {
    if (changes) {
        in->outputs_fresh = 0;
    }
    if (!in->sharing || in->shared[NEWER_INPUTS] == 0.0) {
        return fmi2OK;
    }
    in->shared[NEWER_INPUTS] = 0.0;
    return settle(in, inner.SetReal(in->inner, input_refs, n_inputs, in->shared + SHARED_HEADER));
}

/* Whether a Real's slot is an input's (inputs come first), or any slot at all. */
static int is_input_slot(fmi2ValueReference vr) {
    return slot_of[vr] >= SHARED_HEADER && slot_of[vr] < (long)(SHARED_HEADER + n_inputs);
}

static int is_slot(fmi2ValueReference vr) {
    return slot_of[vr] >= SHARED_HEADER;
}

static int all_are(int (*test)(fmi2ValueReference), const fmi2ValueReference vr[], size_t nvr) {
    for (size_t i = 0; i < nvr; i++) {
        if (!test(vr[i])) {
            return 0;
        }
    }
    return 1;
}

/* fmi2GetReal from the slots, when they hold what the slave would answer; 1 if answered. */
static int get_shared(Instance *in, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    if (!in->outputs_fresh || in->state != STEP_COMPLETE || !all_are(is_slot, vr, nvr)) {
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        value[i] = in->shared[slot_of[vr[i]]];
    }
    return 1;
}

/* fmi2SetReal of inputs only in StepComplete, into the slots for the slave's next doStep (its outputs do not
   change until then); 1 if done. */
static int set_shared(Instance *in, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    if (!in->sharing || in->state != STEP_COMPLETE || !all_are(is_input_slot, vr, nvr)) {
        return 0;
    }
    for (size_t i = 0; i < nvr; i++) {
        in->shared[slot_of[vr[i]]] = value[i];
    }
    in->shared[NEWER_INPUTS] = 1.0;
    return 1;
}

/* After a forwarded fmi2SetReal that succeeded: its inputs into their slots, which mirror the slave's inputs. */
static void mirror_inputs(Instance *in, fmi2Status status, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Real value[]) {
    for (size_t i = 0; in->sharing && status <= fmi2Warning && i < nvr; i++) {
        if (is_input_slot(vr[i])) {
            in->shared[slot_of[vr[i]]] = value[i];
        }
    }
}

#define FORWARD(in, changes)                                                                                  \
    {                                                                                                         \
        fmi2Status handed_over = before_forward(in, changes);                                                 \
        if (handed_over > fmi2Warning) {                                                                      \
            return handed_over;                                                                               \
        }                                                                                                     \
    }

static void forget_categories(Instance *in) {
    for (size_t i = 0; i < in->n_categories; i++) {
        free(in->categories[i]);
    }
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
}

/* --- FMI 2.0: creation and destruction ------------------------------------------------------------------------ */
const char *fmi2GetTypesPlatform(void) {
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void) {
    return fmi2Version;
}

static void host_log(const fmi2CallbackFunctions *functions, fmi2String name, const char *text) {
    log_text(functions->logger, functions->componentEnvironment, name, fmi2Error, "logStatusError", text);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (functions == NULL || functions->logger == NULL) {
        return NULL;
    }
    const char *name = instanceName != NULL ? instanceName : "";
    if (instanceName == NULL || fmuGUID == NULL || fmuResourceLocation == NULL) {
        host_log(functions, name, "fmi2Instantiate: instanceName, fmuGUID and fmuResourceLocation must not be NULL");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        host_log(functions, name, "fmi2Instantiate: " MODEL_IDENTIFIER " is a Co-Simulation FMU only");
        return NULL;
    }
    char folder[PATH_MAX], probe[PATH_MAX + 64], why[8192], text[8400], guid[128];
    if (!own_folder(folder, sizeof folder) || !own_guid(folder, guid, sizeof guid)) {
        host_log(functions, name, "fmi2Instantiate: cannot read the FMU's GUID from resources/fmu_guid.txt");
        return NULL;
    }
    if (strcmp(guid, fmuGUID) != 0) {
        snprintf(text, sizeof text, "fmi2Instantiate: fmuGUID %.200s is not this FMU's, %s", fmuGUID, guid);
        host_log(functions, name, text);
        return NULL;
    }
    pthread_mutex_lock(&lock);
    int ready = 1;
    {
        snprintf(probe, sizeof probe, "%s%s", folder, PROBE_SCRIPT);
        ready = python_runtime_ensure(probe, MIN_PYTHON, why, sizeof why);
        if (!ready) {
            snprintf(text, sizeof text, "fmi2Instantiate: " MODEL_IDENTIFIER " needs Python " MIN_PYTHON " or newer with a "
                     "shared libpython and resources/requirements.txt installed; none fits: %s. Set "
                     PYTHON_VARIABLE " to such a Python, or install what is missing", why);
            fprintf(stderr, "%s\n", text); /* hosts that show no FMI log (ecos) still say why */
        } else if (!(ready = load_inner(folder, why, sizeof why))) {
            snprintf(text, sizeof text, "fmi2Instantiate: %s", why);
        }
    }
    pthread_mutex_unlock(&lock);
    if (!ready) {
        host_log(functions, name, text);
        return NULL;
    }
    Instance *in = calloc(1, sizeof *in);
    if (in == NULL || (in->name = strdup(name)) == NULL) {
        free(in);
        host_log(functions, name, "fmi2Instantiate: out of memory");
        return NULL;
    }
    in->host = *functions;
    in->relay = *functions;
    in->relay.logger = inner_logger;
    in->relay.stepFinished = NULL;
    in->relay.componentEnvironment = in;
    in->logging_on = loggingOn;
    in->state = INSTANTIATED;
    in->inner = inner.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &in->relay, visible,
                                  fmi2True);
    if (in->inner == NULL) {
        free(in->name);
        free(in);
        return NULL;
    }
    if (share(in) > fmi2Warning) {
        host_log(functions, name, "fmi2Instantiate: the Python slave refused the front's shared values");
        inner.FreeInstance(in->inner);
        free(in->shared);
        free(in->name);
        free(in);
        return NULL;
    }
    pthread_mutex_lock(&lock);
    in->next = live;
    live = in;
    pthread_mutex_unlock(&lock);
    return in;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *in = NULL;
    pthread_mutex_lock(&lock);
    for (Instance **link = &live; *link != NULL; link = &(*link)->next) {
        if (*link == (Instance *)c) {
            in = *link;
            *link = in->next;
            break;
        }
    }
    pthread_mutex_unlock(&lock);
    if (in == NULL) {
        return; /* NULL, or freed before */
    }
    if (in->state != FATAL) {
        inner.FreeInstance(in->inner);
    }
    free(in->shared); /* after a Fatal, pythonfmu is never called again: the slave cannot touch it */
    forget_categories(in);
    free(in->name);
    free(in);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", MASK_SetDebugLogging)
    if (nCategories > 0 && categories == NULL) {
        return fail(in, "fmi2SetDebugLogging: categories[] is NULL");
    }
    char **copies = nCategories > 0 ? calloc(nCategories, sizeof *copies) : NULL;
    for (size_t i = 0; i < nCategories; i++) {
        if (copies == NULL || categories[i] == NULL || (copies[i] = strdup(categories[i])) == NULL) {
            for (size_t j = 0; copies != NULL && j < i; j++) {
                free(copies[j]);
            }
            free(copies);
            return fail(in, "fmi2SetDebugLogging: category %zu is NULL or out of memory", i);
        }
    }
    forget_categories(in);
    in->logging_on = loggingOn;
    in->categories = copies;
    in->n_categories = nCategories;
    return fmi2OK;
}

/* --- FMI 2.0: the state machine ------------------------------------------------------------------------------- */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", MASK_SetupExperiment)
    FORWARD(in, 1)
    return settle(in, inner.SetupExperiment(in->inner, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                            stopTime));
}

/* After a call that moves the instance to state: there, unless pythonfmu returned status above Warning. */
static fmi2Status moved(Instance *in, fmi2Status status, int state) {
    if (status <= fmi2Warning) {
        in->state = state;
    }
    return settle(in, status);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN("fmi2EnterInitializationMode", MASK_EnterInitializationMode)
    FORWARD(in, 1)
    return moved(in, inner.EnterInitializationMode(in->inner), INITIALIZATION_MODE);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN("fmi2ExitInitializationMode", MASK_ExitInitializationMode)
    FORWARD(in, 1)
    in->logged = fmi2OK;
    fmi2Status status = inner.ExitInitializationMode(in->inner);
    if (status <= fmi2Warning && in->logged >= fmi2Error) {
        status = fmi2Error; /* the model reported a problem (a bad parameter) in its log */
    }
    return moved(in, status, STEP_COMPLETE);
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN("fmi2Terminate", MASK_Terminate)
    FORWARD(in, 1)
    return moved(in, inner.Terminate(in->inner), TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN("fmi2Reset", MASK_Reset)
    in->outputs_fresh = 0;
    fmi2Status status = inner.Reset(in->inner);
    if (status <= fmi2Warning) {
        in->state = INSTANTIATED;
        status = share(in); /* pythonfmu made a new Python slave */
    }
    return settle(in, status);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    BEGIN("fmi2DoStep", MASK_DoStep)
    in->outputs_fresh = 0;
    if (in->sharing) {
        in->shared[OUTPUTS_WRITTEN] = 0.0; /* the slave takes newer inputs itself */
    }
    fmi2Status status = settle(in, inner.DoStep(in->inner, currentCommunicationPoint, communicationStepSize,
                                                noSetFMUStatePriorToCurrentPoint));
    in->outputs_fresh = in->sharing && status <= fmi2Warning && in->shared[OUTPUTS_WRITTEN] != 0.0;
    return status;
}

/* --- FMI 2.0: getters and setters ----------------------------------------------------------------------------- */
/* Each getter and setter: the state and the references checked, then SHORTCUT (the Reals' shared values), then
   the call forwarded and, for setters, AFTER with its status. */
#define GETTER(Type, TYPE, CType, SHORTCUT)                                                                   \
    fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CType value[]) {    \
        BEGIN("fmi2Get" #Type, MASK_Get)                                                                      \
        if (check_references(in, "fmi2Get" #Type, TYPE, 0, vr, nvr, value) != fmi2OK) {                      \
            return fmi2Error;                                                                                 \
        }                                                                                                     \
        if (nvr == 0 || SHORTCUT) {                                                                           \
            return fmi2OK;                                                                                    \
        }                                                                                                     \
        FORWARD(in, 0)                                                                                        \
        return settle(in, inner.Get##Type(in->inner, vr, nvr, value));                                        \
    }

#define SETTER(Type, TYPE, CType, SHORTCUT, AFTER)                                                            \
    fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,                     \
                             const CType value[]) {                                                           \
        BEGIN("fmi2Set" #Type, MASK_Set)                                                                      \
        if (check_references(in, "fmi2Set" #Type, TYPE, 1, vr, nvr, value) != fmi2OK) {                       \
            return fmi2Error;                                                                                 \
        }                                                                                                     \
        if (nvr == 0 || SHORTCUT) {                                                                           \
            return fmi2OK;                                                                                    \
        }                                                                                                     \
        FORWARD(in, 1)                                                                                        \
        fmi2Status status = settle(in, inner.Set##Type(in->inner, vr, nvr, value));                           \
        AFTER;                                                                                                \
        return status;                                                                                        \
    }

GETTER(Real, REAL, fmi2Real, get_shared(in, vr, nvr, value))
GETTER(Integer, INTEGER, fmi2Integer, 0)
GETTER(Boolean, BOOLEAN, fmi2Boolean, 0)
GETTER(String, STRING, fmi2String, 0)
SETTER(Real, REAL, fmi2Real, set_shared(in, vr, nvr, value), mirror_inputs(in, status, vr, nvr, value))
SETTER(Integer, INTEGER, fmi2Integer, 0, (void)status)
SETTER(Boolean, BOOLEAN, fmi2Boolean, 0, (void)status)
SETTER(String, STRING, fmi2String, 0, (void)status)

/* --- FMI 2.0: FMU states -------------------------------------------------------------------------------------- */
/* A saved state: pythonfmu's, with the front's state at the time, so that restoring it restores both. */
typedef struct {
    uint32_t magic;
    int state;
    fmi2FMUstate inner;
} SavedState;

#define SAVED_STATE_MAGIC 0x54524653u /* "TRFS" */
#define SERIAL_HEADER 5               /* the magic (4 bytes) and the front's state (1 byte) */

static SavedState *saved_state(Instance *in, const char *function, fmi2FMUstate state) {
    SavedState *saved = (SavedState *)state;
    if (saved == NULL || saved->magic != SAVED_STATE_MAGIC) {
        fail(in, "%s: the FMU state is NULL or not one of %s", function, MODEL_IDENTIFIER);
        return NULL;
    }
    return saved;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", MASK_FMUstate)
    if (FMUstate == NULL) {
        return fail(in, "fmi2GetFMUstate: FMUstate is NULL");
    }
    SavedState *saved = (SavedState *)*FMUstate;
    if (saved != NULL && saved_state(in, "fmi2GetFMUstate", saved) == NULL) {
        return fmi2Error;
    }
    FORWARD(in, 0)
    fmi2FMUstate captured = NULL;
    fmi2Status status = settle(in, inner.GetFMUstate(in->inner, &captured));
    if (status > fmi2Warning) {
        return status;
    }
    if (saved == NULL && (saved = calloc(1, sizeof *saved)) == NULL) {
        inner.FreeFMUstate(in->inner, &captured);
        return fail(in, "fmi2GetFMUstate: out of memory");
    }
    if (saved->inner != NULL) {
        inner.FreeFMUstate(in->inner, &saved->inner); /* the state given to be overwritten */
    }
    saved->magic = SAVED_STATE_MAGIC;
    saved->state = in->state;
    saved->inner = captured;
    *FMUstate = saved;
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", MASK_FMUstate)
    SavedState *saved = saved_state(in, "fmi2SetFMUstate", FMUstate);
    if (saved == NULL) {
        return fmi2Error;
    }
    FORWARD(in, 1)
    fmi2Status status = inner.SetFMUstate(in->inner, saved->inner);
    if (status <= fmi2Warning) {
        in->state = saved->state;
        pull_inputs(in); /* the state's inputs */
    }
    return settle(in, status);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", MASK_FMUstate)
    if (FMUstate == NULL) {
        return fail(in, "fmi2FreeFMUstate: FMUstate is NULL");
    }
    if (*FMUstate == NULL) {
        return fmi2OK;
    }
    SavedState *saved = saved_state(in, "fmi2FreeFMUstate", *FMUstate);
    if (saved == NULL) {
        return fmi2Error;
    }
    fmi2Status status = inner.FreeFMUstate(in->inner, &saved->inner);
    saved->magic = 0;
    free(saved);
    *FMUstate = NULL;
    return settle(in, status);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", MASK_FMUstate)
    SavedState *saved = saved_state(in, "fmi2SerializedFMUstateSize", FMUstate);
    if (saved == NULL) {
        return fmi2Error;
    }
    if (size == NULL) {
        return fail(in, "fmi2SerializedFMUstateSize: size is NULL");
    }
    size_t inner_size = 0;
    fmi2Status status = settle(in, inner.SerializedFMUstateSize(in->inner, saved->inner, &inner_size));
    *size = inner_size + SERIAL_HEADER;
    return status;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN("fmi2SerializeFMUstate", MASK_FMUstate)
    SavedState *saved = saved_state(in, "fmi2SerializeFMUstate", FMUstate);
    if (saved == NULL) {
        return fmi2Error;
    }
    size_t inner_size = 0;
    fmi2Status status = settle(in, inner.SerializedFMUstateSize(in->inner, saved->inner, &inner_size));
    if (status > fmi2Warning) {
        return status;
    }
    if (serializedState == NULL || size != inner_size + SERIAL_HEADER) {
        return fail(in, "fmi2SerializeFMUstate: expected a buffer of %zu bytes, got %zu%s",
                    inner_size + SERIAL_HEADER, size, serializedState == NULL ? " at NULL" : "");
    }
    uint32_t magic = SAVED_STATE_MAGIC;
    memcpy(serializedState, &magic, 4);
    serializedState[4] = (fmi2Byte)saved->state;
    return settle(in, inner.SerializeFMUstate(in->inner, saved->inner, serializedState + SERIAL_HEADER, inner_size));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", MASK_FMUstate)
    uint32_t magic = 0;
    if (serializedState != NULL && size > SERIAL_HEADER) {
        memcpy(&magic, serializedState, 4);
    }
    int state = magic == SAVED_STATE_MAGIC ? (unsigned char)serializedState[4] : 0;
    if (FMUstate == NULL || magic != SAVED_STATE_MAGIC || !(state & ANY_STATE) || (state & (state - 1))) {
        return fail(in, "fmi2DeSerializeFMUstate: the bytes are not a serialized state of %s", MODEL_IDENTIFIER);
    }
    SavedState *saved = calloc(1, sizeof *saved);
    if (saved == NULL) {
        return fail(in, "fmi2DeSerializeFMUstate: out of memory");
    }
    fmi2Status status = settle(in, inner.DeSerializeFMUstate(in->inner, serializedState + SERIAL_HEADER,
                                                             size - SERIAL_HEADER, &saved->inner));
    if (status > fmi2Warning) {
        free(saved);
        return status;
    }
    saved->magic = SAVED_STATE_MAGIC;
    saved->state = state;
    *FMUstate = saved;
    return status;
}

/* --- FMI 2.0: status and what the FMU does not support ------------------------------------------------------- */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN("fmi2GetStatus", MASK_GetStatus)
    FORWARD(in, 0)
    return value == NULL ? fail(in, "fmi2GetStatus: value is NULL") : settle(in, inner.GetStatus(in->inner, s, value));
}

#define STATUS_GETTER(Type, CType)                                                                            \
    fmi2Status fmi2Get##Type##Status(fmi2Component c, const fmi2StatusKind s, CType *value) {                \
        BEGIN("fmi2Get" #Type "Status", MASK_GetStatus)                                                       \
        if (value == NULL) {                                                                                  \
            return fail(in, "fmi2Get" #Type "Status: value is NULL");                                         \
        }                                                                                                     \
        FORWARD(in, 0)                                                                                        \
        return settle(in, inner.Get##Type##Status(in->inner, s, value));                                      \
    }

STATUS_GETTER(Real, fmi2Real)
STATUS_GETTER(Integer, fmi2Integer)
STATUS_GETTER(Boolean, fmi2Boolean)
STATUS_GETTER(String, fmi2String)

static fmi2Status unsupported(fmi2Component c, const char *function, const char *why) {
    BEGIN(function, ANY_STATE)
    return fail(in, "%s: not supported: %s", function, why);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative is false");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending");
}
