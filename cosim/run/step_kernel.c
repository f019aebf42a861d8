/* The master's stepping loop over a block of communication steps, in C (cosim/run/step_kernel.py loads it).

   The master (cosim/run/master.py) prepares everything in Python: fmpy loads and instantiates the FMUs, the
   master initialises them, sets the signals' changes between blocks, and records and writes the rows. Only the
   steps themselves run here: per step and component, in the system's order, the connected inputs copied from
   the latest outputs of their sources and set with fmi2SetReal, fmi2DoStep, and fmi2GetReal of the outputs
   straight into the recording block. These are the same FMI calls, with the same values, in the same order as
   the master's Python loops make them, so the trajectories are the same bits; the loop only saves the cost of
   a Python call of each FMI function (about 1 us each through ctypes, six per step for two FMUs).

   The FMI functions are the FMU's own (their addresses come from fmpy's loaded library); this file includes
   no FMI or Python header and calls through its own function pointer types, which match FMI 2.0's (fmi2Status
   and fmi2Boolean are int, fmi2ValueReference unsigned int, fmi2Real double, fmi2Component void *).

   Built by step_kernel.py with -ffp-contract=off, so that t = t0 + k * h is the double Python computes. */
#include <stddef.h>

typedef int (*SetRealFunction)(void *component, const unsigned int vr[], size_t nvr, const double value[]);
typedef int (*DoStepFunction)(void *component, double current_time, double step_size, int no_prior_state);
typedef int (*GetRealFunction)(void *component, const unsigned int vr[], size_t nvr, double value[]);

/* One component of the system, in the system's order (the master's ComponentPlan). */
typedef struct {
    void *component;               /* the fmi2Component */
    SetRealFunction set_real;
    DoStepFunction do_step;
    GetRealFunction get_real;
    const unsigned int *input_refs; /* NULL: no inputs (no fmi2SetReal) */
    size_t input_count;
    double *input_values;          /* the inputs' values; the master writes the signals' changes here */
    const long *feeds;             /* per connection: input index, source position, source's output index */
    size_t feed_count;
    const unsigned int *output_refs;
    size_t output_count;
    size_t column;                 /* the block column of its first output */
} Component;

/* Where a block stopped: the step, the component's position, the call and its status. */
typedef struct {
    long step;
    long position;
    long call; /* CALL_SET_REAL, CALL_DO_STEP or CALL_GET_REAL */
    long status;
} Stop;

enum { CALL_SET_REAL, CALL_DO_STEP, CALL_GET_REAL };
#define FMI2_WARNING 1
#define FMI2_TRUE 1

static int set_inputs(const Component *c, double *const latest[], Stop *stop, long k, long position) {
    if (c->input_refs == NULL) {
        return 1;
    }
    for (size_t f = 0; f < c->feed_count; f++) {
        const long *feed = c->feeds + 3 * f;
        c->input_values[feed[0]] = latest[feed[1]][feed[2]];
    }
    int status = c->set_real(c->component, c->input_refs, c->input_count, c->input_values);
    if (status > FMI2_WARNING) {
        *stop = (Stop){k, position, CALL_SET_REAL, status};
        return 0;
    }
    return 1;
}

static int do_step(const Component *c, double t, double h, Stop *stop, long k, long position) {
    int status = c->do_step(c->component, t, h, FMI2_TRUE);
    if (status > FMI2_WARNING) {
        *stop = (Stop){k, position, CALL_DO_STEP, status};
        return 0;
    }
    return 1;
}

static int get_outputs(const Component *c, double *row, Stop *stop, long k, long position) {
    int status = c->get_real(c->component, c->output_refs, c->output_count, row + c->column);
    if (status > FMI2_WARNING) {
        *stop = (Stop){k, position, CALL_GET_REAL, status};
        return 0;
    }
    return 1;
}

/* One step at time t, each component on the outputs of those before it in this step (Gauss-Seidel); the outputs
   go to row, and latest[i] to component i's part of it. 0 with *stop filled in at a call above Warning. */
static int gauss_seidel_step(const Component components[], long n_components, double *latest[], double t, double h,
                             long k, double *row, Stop *stop) {
    for (long i = 0; i < n_components; i++) {
        const Component *c = &components[i];
        if (!set_inputs(c, latest, stop, k, i) || !do_step(c, t, h, stop, k, i) || !get_outputs(c, row, stop, k, i)) {
            return 0;
        }
        latest[i] = row + c->column;
    }
    return 1;
}

/* The same step with every component on the outputs of the previous step (Jacobi): every input set, then every
   doStep, then every getReal. */
static int jacobi_step(const Component components[], long n_components, double *latest[], double t, double h, long k,
                       double *row, Stop *stop) {
    for (long i = 0; i < n_components; i++) {
        if (!set_inputs(&components[i], latest, stop, k, i)) {
            return 0;
        }
    }
    for (long i = 0; i < n_components; i++) {
        if (!do_step(&components[i], t, h, stop, k, i)) {
            return 0;
        }
    }
    for (long i = 0; i < n_components; i++) {
        if (!get_outputs(&components[i], row, stop, k, i)) {
            return 0;
        }
    }
    for (long i = 0; i < n_components; i++) {
        latest[i] = row + components[i].column;
    }
    return 1;
}

typedef int (*StepFunction)(const Component[], long, double *[], double, double, long, double *, Stop *);

/* Steps k_first .. k_end - 1 of step: step k at t = t0 + k h, its outputs into the block's row k - base (block:
   rows of width doubles); latest[i] points at component i's latest outputs. Returns the steps done: k_end -
   k_first, or fewer with *stop filled in. */
static long steps(StepFunction step, const Component components[], long n_components, double *latest[], double t0,
                  double h, long k_first, long k_end, long base, double *block, long width, Stop *stop) {
    for (long k = k_first; k < k_end; k++) {
        if (!step(components, n_components, latest, t0 + (double)k * h, h, k, block + (k - base) * width, stop)) {
            return k - k_first;
        }
    }
    return k_end - k_first;
}

/* The Gauss-Seidel steps (see steps). */
long tras_gauss_seidel_steps(const Component components[], long n_components, double *latest[], double t0, double h,
                             long k_first, long k_end, long base, double *block, long width, Stop *stop) {
    return steps(gauss_seidel_step, components, n_components, latest, t0, h, k_first, k_end, base, block, width, stop);
}

/* The Jacobi steps (see steps). */
long tras_jacobi_steps(const Component components[], long n_components, double *latest[], double t0, double h,
                       long k_first, long k_end, long base, double *block, long width, Stop *stop) {
    return steps(jacobi_step, components, n_components, latest, t0, h, k_first, k_end, base, block, width, stop);
}
