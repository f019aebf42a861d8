/* The Python runtime under the FMU's C front: the interpreter already in the process, or one found,
   loaded (RTLD_GLOBAL) and started. See python_runtime.c. */
#ifndef FMI_FRONT_PYTHON_RUNTIME_H
#define FMI_FRONT_PYTHON_RUNTIME_H

#include <stddef.h>

/* Name of the environment variable that names the Python to use. */
#define PYTHON_VARIABLE "TRAS_COSIM_PYTHON"

/* Make sure an initialised Python runs in this process. probe_script is find_python.py in the FMU's
   resources, recorded_python the interpreter recorded at build time. Returns 1 when Python runs, else 0
   with one line in why (what was tried and why it did not fit). Serialised by the caller's lock. */
int python_runtime_ensure(const char *probe_script, const char *recorded_python, char *why, size_t why_size);

#endif
