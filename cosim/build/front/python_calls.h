/* Calls from the FMU's C front into its Python slave through the CPython C API, resolved at run time. See
   python_calls.c. */
#ifndef FMI_FRONT_PYTHON_CALLS_H
#define FMI_FRONT_PYTHON_CALLS_H

#include <stddef.h>
#include <stdint.h>

/* What the front keeps to step a slave without pythonfmu: strong references to the slave's do_step function,
   the slave and its log queue (a list of LogMsg), or three NULLs. */
typedef struct {
    void *function;
    void *slave;
    void *log_queue;
} PythonStepper;

/* Where the messages a step queued go, in order: status (fmi2Status), category ("" for None) and text. */
typedef void PythonLogSink(void *context, int status, const char *category, const char *message);

/* Take strong references to the objects at the three addresses (the GIL taken and released here); 1 if
   taken, 0 if the C API the calls need is not in the process (the stepper stays empty). */
int python_stepper_take(PythonStepper *stepper, uintptr_t function, uintptr_t slave, uintptr_t log_queue);

/* Drop the references, under the GIL, while Python runs (after it was finalised there is nothing to drop); the
   stepper is empty afterwards. Harmless on an empty stepper. */
void python_stepper_drop(PythonStepper *stepper);

/* function(slave, t, h) under the GIL, then each message it queued to sink and the queue emptied. 1 if it
   returned a true value, 0 a false one, -1 if an exception escaped (its type and text in why, the error
   cleared). */
int python_stepper_call(const PythonStepper *stepper, double t, double h, PythonLogSink *sink, void *context,
                        char *why, size_t why_size);

#endif
