/*
 * The FMU's loader: binaries/linux64/<modelIdentifier>.so (FMI 2.0) or
 * binaries/x86_64-linux/<modelIdentifier>.so (FMI 3.0), built by `camless-fmu build`.
 *
 * pythonfmu's library (shipped beside it as STOCK_LIBRARY) runs the model's Python code, but it
 * does not link libpython: it expects a Python in the process. The loader puts one there when
 * the first instance is made, then loads pythonfmu's library and forwards every FMI call to it
 * (fmi2.c, fmi3.c). How the Python is found (python.c, docs/import-guide.md, "What your machine
 * needs"):
 *
 *   1. a Python already running in the process (a Python host such as fmpy) is used as it is;
 *      a libpython loaded but not started (LD_PRELOAD) is started: two cannot share a process;
 *   2. else the one the user names: the environment variable PYTHON_ENV, else the first line
 *      of the file PYTHON_FILE in the FMU's resources/ (a python executable, a venv's too, or
 *      a libpython beside its executable);
 *   3. else the first python3 on PATH.
 *
 * The Python found is run once as a child process first (its version, its shared libpython, the
 * GIL, numpy), so a broken one fails there and not in the host; it is then started with the
 * environment ignored (as `python -E`): PYTHONHOME and PYTHONPATH cannot point it elsewhere.
 * Every failure is one log message through the host's logger naming what is missing and how to
 * supply it, and a NULL instance; the host process goes on.
 */
#ifndef CAMLESS_LOADER_H
#define CAMLESS_LOADER_H

#include <stddef.h>

/* the names a user sets (docs/import-guide.md states them; tests/test_loader.py checks) */
#define PYTHON_ENV "CAMLESS_FMU_PYTHON"
#define PYTHON_FILE "camless_fmu_python.txt"
/* pythonfmu's library, beside the loader */
#define STOCK_LIBRARY "libpythonfmu-export.so"
/* the Python versions the FMUs are built and tested for */
#define PYTHON_MIN_MINOR 10
#define PYTHON_MAX_MINOR 13

/* the status of a message, the same numbers in FMI 2.0 and 3.0 */
enum { LOG_OK = 0, LOG_WARNING = 1, LOG_ERROR = 3 };

/* writes one message to the host (FMI version specific) */
typedef void log_fn(void *host, int status, const char *message);
/* looks up the functions of pythonfmu's library; returns the name of one it lacks, or NULL */
typedef const char *bind_fn(void *library);

/*
 * pythonfmu's library, loaded into a process that runs a Python with numpy, or NULL after one
 * error message. resources: the FMU's resources folder (or NULL); verbose: also log which
 * Python the loader started (nothing in a Python host). Thread-safe; the Python is found and
 * started once per process, also where several FMUs (each with its own copy of the loader) are
 * instantiated at once.
 */
void *load_pythonfmu(const char *resources, bind_fn *bind, log_fn *log, void *host, int verbose);

/* dlsym (in python.c, where the symbol versions of the dl functions are chosen) */
void *library_symbol(void *library, const char *name);

/* the local path of a file:// URI (percent-decoded), malloc'ed, or NULL */
char *path_from_uri(const char *uri);

#endif
