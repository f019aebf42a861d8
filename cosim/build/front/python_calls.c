/* Calls from the FMU's C front into its Python slave through the CPython C API, resolved at run time.

   pythonfmu's doStep wrapper costs about 2 us a call: it looks the method up by name and builds an argument
   tuple on every call, then builds four Python strings to read a log queue that is nearly always empty. The
   front steps the slave itself where the slave offers what that needs (fmi_front.c, "the shared values"): the
   slave's do_step function, the slave and its log queue, which the front holds strong references to.

   The functions are looked up with dlsym(RTLD_DEFAULT, ...) the first time they are needed: by then libpython is
   in the process (the host's own Python, whose executable exports its symbols, as Debian's python3.11 does, or
   the libpython python_runtime.c loaded RTLD_GLOBAL). Nothing is linked to libpython at build time and no Python
   header is used, so the one binary serves every Python 3.11 or newer: the calls are the stable C API's (Py_IncRef
   and Py_DecRef rather than the macros), with PyObject_Vectorcall (exported since 3.9). If one is missing, the
   stepper is never taken and the front forwards fmi2DoStep to pythonfmu. */
#define _GNU_SOURCE
#include "python_calls.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>

typedef struct PyObject PyObject; /* opaque: only pointers to it are passed around */
typedef ptrdiff_t Py_ssize_t;

static struct {
    int (*IsInitialized)(void);
    int (*GILState_Ensure)(void); /* PyGILState_STATE is an enum */
    void (*GILState_Release)(int);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *); /* Py_DecRef is Py_XDECREF: NULL is allowed */
    PyObject *(*Float_FromDouble)(double);
    PyObject *(*Vectorcall)(PyObject *, PyObject *const *, size_t, PyObject *);
    int (*IsTrue)(PyObject *);
    Py_ssize_t (*List_Size)(PyObject *);
    PyObject *(*List_GetItem)(PyObject *, Py_ssize_t); /* a borrowed reference */
    int (*List_SetSlice)(PyObject *, Py_ssize_t, Py_ssize_t, PyObject *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    long (*Long_AsLong)(PyObject *);
    const char *(*Unicode_AsUTF8)(PyObject *);
    PyObject *(*Str)(PyObject *);
    void (*Err_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*Err_NormalizeException)(PyObject **, PyObject **, PyObject **);
    void (*Err_Clear)(void);
    PyObject *None;
} py;

static int available;
static pthread_once_t resolved = PTHREAD_ONCE_INIT;

static void resolve(void) {
    int complete = 1;
#define FIND(field, name)                                                                                     \
    py.field = (__typeof__(py.field))dlsym(RTLD_DEFAULT, name);                                              \
    complete = complete && py.field != NULL;
    FIND(IsInitialized, "Py_IsInitialized") FIND(GILState_Ensure, "PyGILState_Ensure")
    FIND(GILState_Release, "PyGILState_Release") FIND(IncRef, "Py_IncRef") FIND(DecRef, "Py_DecRef")
    FIND(Float_FromDouble, "PyFloat_FromDouble") FIND(Vectorcall, "PyObject_Vectorcall")
    FIND(IsTrue, "PyObject_IsTrue") FIND(List_Size, "PyList_Size") FIND(List_GetItem, "PyList_GetItem")
    FIND(List_SetSlice, "PyList_SetSlice") FIND(GetAttrString, "PyObject_GetAttrString")
    FIND(Long_AsLong, "PyLong_AsLong") FIND(Unicode_AsUTF8, "PyUnicode_AsUTF8") FIND(Str, "PyObject_Str")
    FIND(Err_Fetch, "PyErr_Fetch") FIND(Err_NormalizeException, "PyErr_NormalizeException")
    FIND(Err_Clear, "PyErr_Clear") FIND(None, "_Py_NoneStruct")
#undef FIND
    available = complete && py.IsInitialized();
}

int python_stepper_take(PythonStepper *stepper, uintptr_t function, uintptr_t slave, uintptr_t log_queue) {
    pthread_once(&resolved, resolve);
    stepper->function = stepper->slave = stepper->log_queue = NULL;
    if (!available || function == 0 || slave == 0 || log_queue == 0) {
        return 0;
    }
    int gil = py.GILState_Ensure();
    stepper->function = (void *)function;
    stepper->slave = (void *)slave;
    stepper->log_queue = (void *)log_queue;
    py.IncRef(stepper->function);
    py.IncRef(stepper->slave);
    py.IncRef(stepper->log_queue);
    py.GILState_Release(gil);
    return 1;
}

void python_stepper_drop(PythonStepper *stepper) {
    if (stepper->function != NULL && py.IsInitialized()) {
        int gil = py.GILState_Ensure();
        py.DecRef(stepper->function);
        py.DecRef(stepper->slave);
        py.DecRef(stepper->log_queue);
        py.GILState_Release(gil);
    }
    stepper->function = stepper->slave = stepper->log_queue = NULL;
}

/* The UTF-8 text of a str object (a new reference or NULL, dropped here), or fallback (an error cleared). */
static const char *text_of(PyObject *object, const char *fallback) {
    const char *text = object != NULL ? py.Unicode_AsUTF8(object) : NULL;
    if (text == NULL) {
        py.Err_Clear();
        return fallback;
    }
    return text;
}

/* Each LogMsg in the queue (status, category, msg) to sink, in order; then the queue emptied. */
static void deliver_messages(PyObject *queue, PythonLogSink *sink, void *context) {
    Py_ssize_t size = py.List_Size(queue);
    for (Py_ssize_t i = 0; i < size; i++) {
        PyObject *message = py.List_GetItem(queue, i);
        PyObject *status = py.GetAttrString(message, "status");
        PyObject *category = py.GetAttrString(message, "category");
        PyObject *text = py.GetAttrString(message, "msg");
        long level = status != NULL ? py.Long_AsLong(status) : -1;
        if (level < 0 || level > 4) {
            py.Err_Clear();
            level = 3; /* fmi2Error: a message that does not say its status is not taken lightly */
        }
        sink(context, (int)level, category == py.None ? "" : text_of(category, ""),
             text_of(text, "(a log message whose text is not a str)"));
        py.DecRef(status);
        py.DecRef(category);
        py.DecRef(text);
    }
    if (size > 0 && py.List_SetSlice(queue, 0, size, NULL) != 0) {
        py.Err_Clear();
    }
}

/* The pending exception as "type: text" in why, and cleared. */
static void describe_exception(char *why, size_t why_size) {
    PyObject *type = NULL, *value = NULL, *traceback = NULL;
    py.Err_Fetch(&type, &value, &traceback);
    py.Err_NormalizeException(&type, &value, &traceback);
    PyObject *name = type != NULL ? py.GetAttrString(type, "__name__") : NULL;
    PyObject *text = value != NULL ? py.Str(value) : NULL;
    const char *name_text = text_of(name, "an exception");
    const char *value_text = text_of(text, "");
    snprintf(why, why_size, "%s%s%s", name_text, *value_text ? ": " : "", value_text);
    py.DecRef(name);
    py.DecRef(text);
    py.DecRef(type);
    py.DecRef(value);
    py.DecRef(traceback);
    py.Err_Clear();
}

int python_stepper_call(const PythonStepper *stepper, double t, double h, PythonLogSink *sink, void *context,
                        char *why, size_t why_size) {
    int gil = py.GILState_Ensure();
    PyObject *arguments[3] = {stepper->slave, py.Float_FromDouble(t), py.Float_FromDouble(h)};
    PyObject *result = arguments[1] != NULL && arguments[2] != NULL
                           ? py.Vectorcall(stepper->function, arguments, 3, NULL)
                           : NULL;
    py.DecRef(arguments[1]);
    py.DecRef(arguments[2]);
    int truth = result != NULL ? py.IsTrue(result) : -1;
    py.DecRef(result);
    if (truth < 0) {
        describe_exception(why, why_size);
    }
    deliver_messages(stepper->log_queue, sink, context);
    py.GILState_Release(gil);
    return truth;
}
