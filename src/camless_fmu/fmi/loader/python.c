/*
 * Find, check and start a Python for pythonfmu's library, then load that library (loader.h).
 */
#define _GNU_SOURCE
#include "loader.h"

#include <ctype.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <link.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <wchar.h>

#if defined(__x86_64__) && defined(__GLIBC__)
/* glibc 2.34 moved dlopen and its kin into libc under a new symbol version. Referring to the
 * version every glibc has (GLIBC_2.2.5: libdl.so.2 before 2.34, linked by the build) keeps the
 * loader loadable wherever pythonfmu's own library is: it adds no glibc requirement. */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");
#endif

extern char **environ;

/* a message longer than its buffer is cut short, on purpose (a path never is: format_path) */
#pragma GCC diagnostic ignored "-Wformat-truncation"

#define MSG 2048
#define PROBE_TIMEOUT_S 120

/* The C API used here, looked up in the libpython found: the stable ABI and the configuration
 * functions of Python < 3.14 (PyConfig's layout differs between versions; these do not). */
static struct {
    int (*IsInitialized)(void);
    const char *(*GetVersion)(void);
    void (*InitializeEx)(int);
    void (*SetProgramName)(const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    int *IgnoreEnvironmentFlag;
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    void *(*SaveThread)(void);
    void *(*ImportModule)(const char *);
    void (*Fetch)(void **, void **, void **);
    void (*Clear)(void);
    void *(*GetAttrString)(void *, const char *);
    void *(*Str)(void *);
    const char *(*AsUTF8)(void *);
    void (*DecRef)(void *);
} py;

static const char *resolve_python(void *lib)
{
#define SYM(field, name) \
    if (!(*(void **)&py.field = dlsym(lib, name))) return name;
    SYM(IsInitialized, "Py_IsInitialized")
    SYM(GetVersion, "Py_GetVersion")
    SYM(InitializeEx, "Py_InitializeEx")
    SYM(SetProgramName, "Py_SetProgramName")
    SYM(DecodeLocale, "Py_DecodeLocale")
    SYM(IgnoreEnvironmentFlag, "Py_IgnoreEnvironmentFlag")
    SYM(GILState_Ensure, "PyGILState_Ensure")
    SYM(GILState_Release, "PyGILState_Release")
    SYM(SaveThread, "PyEval_SaveThread")
    SYM(ImportModule, "PyImport_ImportModule")
    SYM(Fetch, "PyErr_Fetch")
    SYM(Clear, "PyErr_Clear")
    SYM(GetAttrString, "PyObject_GetAttrString")
    SYM(Str, "PyObject_Str")
    SYM(AsUTF8, "PyUnicode_AsUTF8")
    SYM(DecRef, "Py_DecRef")
#undef SYM
    return NULL;
}

/* snprintf for a path, which is used only whole: 1, or 0 and "" where it does not fit */
__attribute__((format(printf, 3, 4)))
static int format_path(char *out, size_t n, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int len = vsnprintf(out, n, format, ap);
    va_end(ap);
    if (len >= 0 && (size_t)len < n) return 1;
    out[0] = '\0';
    return 0;
}

/* what a Python says of itself when run as a child process (PROBE) */
struct probe {
    int major, minor, micro;
    char libdir[PATH_MAX], instsoname[256], ldlibrary[256], shared[16], gil_disabled[16], executable[PATH_MAX];
    char numpy[512];     /* "numpy <version>" or "no numpy: <exception>" */
};

/* One write, so that nothing the interpreter writes to stderr lands inside it. The current
 * folder (sys.path[0] of -c) goes first: the interpreter the loader starts does not have it. */
static const char PROBE[] =
    "import sys\n"
    "if sys.path and sys.path[0] == '':\n"
    "    del sys.path[0]\n"
    "import sysconfig\n"
    "v = sys.version_info\n"
    "out = ['camless-probe %d %d %d' % tuple(v[:3])]\n"
    "out += [str(sysconfig.get_config_var(k) or '') for k in ('LIBDIR', 'INSTSONAME', 'LDLIBRARY',"
    " 'Py_ENABLE_SHARED', 'Py_GIL_DISABLED')]\n"
    "out.append(sys.executable)\n"
    "try:\n"
    "    import numpy\n"
    "    out.append('numpy ' + numpy.__version__)\n"
    "except BaseException as e:\n"
    "    out.append('no numpy: %s: %s' % (type(e).__name__, ' '.join(str(e).split())[:300]))\n"
    "sys.stdout.write('\\n'.join(out) + '\\n')\n"
    "sys.stdout.flush()\n";

static void last_line(const char *text, char *out, size_t n)
{
    const char *end = text + strlen(text), *start;
    while (end > text && isspace((unsigned char)end[-1])) end--;
    for (start = end; start > text && start[-1] != '\n'; start--) {}
    snprintf(out, n, "%.*s", (int)(end - start > 300 ? 300 : end - start), start);
}

/* The output of a child until it closes it or the deadline passes (then it is killed), and its
 * exit status; 1 if it timed out. Where the output overflows `out`, its first half goes: the
 * answer is written last. */
static int read_child(pid_t pid, int fd, char *out, size_t size, int *status)
{
    size_t len = 0;
    time_t deadline = time(NULL) + PROBE_TIMEOUT_S;
    int timed_out = 0;
    for (;;) {
        struct pollfd pfd = {fd, POLLIN, 0};
        int left = (int)(deadline - time(NULL));
        if (left <= 0) { timed_out = 1; break; }
        int r = poll(&pfd, 1, left * 1000);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) { timed_out = r == 0; break; }
        ssize_t got = read(fd, out + len, size - 1 - len);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        len += (size_t)got;
        if (len == size - 1) {
            memmove(out, out + size / 2, len - size / 2);
            len -= size / 2;
        }
    }
    out[len] = '\0';
    if (timed_out) kill(pid, SIGKILL);
    *status = 0;
    while (waitpid(pid, status, 0) < 0 && errno == EINTR) {}
    return timed_out;
}

/* Run `exe -E -c PROBE` (the environment ignored, as the Python is started later); 0 and *p
 * filled, or -1 and why in err. */
static int probe_python(const char *exe, struct probe *p, char *err, size_t n)
{
    int fd[2];
    if (pipe2(fd, O_CLOEXEC)) {
        snprintf(err, n, "pipe: %s", strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 1);
    posix_spawn_file_actions_adddup2(&fa, fd[1], 2);
    char *argv[] = {(char *)exe, "-E", "-c", (char *)PROBE, NULL};
    pid_t pid;
    int rc = posix_spawn(&pid, exe, &fa, NULL, argv, environ);
    posix_spawn_file_actions_destroy(&fa);
    close(fd[1]);
    if (rc) {
        close(fd[0]);
        snprintf(err, n, "%s", strerror(rc));
        return -1;
    }
    static char out[16384];   /* under the loaders' lock */
    int status;
    int timed_out = read_child(pid, fd[0], out, sizeof out, &status);
    close(fd[0]);
    if (timed_out) {
        snprintf(err, n, "it did not answer within %d s", PROBE_TIMEOUT_S);
        return -1;
    }
    char *at = strstr(out, "camless-probe "), *fields[8] = {0};
    int k = 0;
    for (char *s = at; k < 8 && s; k++) {
        fields[k] = s;
        if ((s = strchr(s, '\n'))) *s++ = '\0';
    }
    if (k < 8 || sscanf(fields[0], "camless-probe %d %d %d", &p->major, &p->minor, &p->micro) != 3) {
        char line[400];
        last_line(out, line, sizeof line);
        if (WIFSIGNALED(status))
            snprintf(err, n, "it was killed by signal %d (%s)", WTERMSIG(status), line[0] ? line : "no output");
        else if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && !line[0])
            snprintf(err, n, "it cannot be executed");
        else
            snprintf(err, n, "it does not start (%s)", line[0] ? line : "no output");
        return -1;
    }
    format_path(p->libdir, sizeof p->libdir, "%s", fields[1]);
    snprintf(p->instsoname, sizeof p->instsoname, "%s", fields[2]);
    snprintf(p->ldlibrary, sizeof p->ldlibrary, "%s", fields[3]);
    snprintf(p->shared, sizeof p->shared, "%s", fields[4]);
    snprintf(p->gil_disabled, sizeof p->gil_disabled, "%s", fields[5]);
    format_path(p->executable, sizeof p->executable, "%s", fields[6][0] ? fields[6] : exe);
    snprintf(p->numpy, sizeof p->numpy, "%s", fields[7]);
    return 0;
}

static int is_executable(const char *path)
{
    if (!path[0] || access(path, X_OK) != 0) return 0;
    /* not a folder (stat would need glibc 2.33: this says it with what every glibc has) */
    int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) close(fd);
    return fd < 0;
}

static int is_libpython(const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    return strncmp(base, "libpython3", 10) == 0 && strstr(base, ".so") != NULL;
}

/* the python3.X of a libpython3.X: <prefix>/bin beside <prefix>/lib or <prefix>/lib/<arch> */
static int executable_of(const char *lib, char *exe, size_t n)
{
    char real[PATH_MAX];
    int major, minor;
    if (!realpath(lib, real)) return 0;
    char *base = strrchr(real, '/');
    if (!base || sscanf(base + 1, "libpython%d.%d", &major, &minor) != 2) return 0;
    *base = '\0';
    const char *up[] = {"..", "../.."};
    for (int i = 0; i < 2; i++) {
        char candidate[PATH_MAX], resolved[PATH_MAX];
        if (format_path(candidate, sizeof candidate, "%s/%s/bin/python%d.%d", real, up[i], major, minor) &&
            is_executable(candidate))
            return format_path(exe, n, "%s", realpath(candidate, resolved) ? resolved : candidate);
    }
    return 0;
}

static int first_on_path(const char *name, char *exe, size_t n)
{
    const char *path = getenv("PATH");
    if (!path) path = "/usr/local/bin:/usr/bin:/bin";
    for (const char *s = path;; s++) {
        const char *e = strchr(s, ':');
        size_t len = e ? (size_t)(e - s) : strlen(s);
        int fits = len ? format_path(exe, n, "%.*s/%s", (int)len, s, name)
                       : format_path(exe, n, "./%s", name);      /* an empty entry is the current folder */
        if (fits && is_executable(exe)) return 1;
        if (!e) return 0;
        s = e;
    }
}

/* the user's choice: PYTHON_ENV, else the first line of resources/PYTHON_FILE; where says which */
static int named_python(const char *resources, char *value, size_t n, char *where, size_t wn)
{
    const char *env = getenv(PYTHON_ENV);
    if (env && env[0]) {
        format_path(value, n, "%s", env);
        snprintf(where, wn, "%s=%s", PYTHON_ENV, env);
        return 1;
    }
    char file[PATH_MAX], line[PATH_MAX];
    if (!resources || !format_path(file, sizeof file, "%s/%s", resources, PYTHON_FILE)) return 0;
    FILE *f = fopen(file, "r");
    if (!f) return 0;
    int got = fgets(line, sizeof line, f) != NULL;
    fclose(f);
    line[strcspn(line, "\r\n")] = '\0';
    if (!got || !line[0]) return 0;
    if (line[0] == '/') format_path(value, n, "%s", line);
    else format_path(value, n, "%s/%s", resources, line);     /* relative to resources/ */
    snprintf(where, wn, "resources/%s: %s", PYTHON_FILE, line);
    return 1;
}

/* the real path of the folder of path */
static int folder_of(const char *path, char *out)
{
    char dir[PATH_MAX];
    const char *slash = strrchr(path, '/');
    if (!slash) return realpath(".", out) != NULL;
    if (!format_path(dir, sizeof dir, "%.*s", (int)(slash - path), path)) return 0;
    return realpath(dir[0] ? dir : "/", out) != NULL;
}

/* the same program in the same folder (a virtual environment is the folder of its python) */
static int same_program(const char *a, const char *b)
{
    char ra[PATH_MAX], rb[PATH_MAX], da[PATH_MAX], db[PATH_MAX];
    return realpath(a, ra) && realpath(b, rb) && strcmp(ra, rb) == 0 && folder_of(a, da) && folder_of(b, db) &&
           strcmp(da, db) == 0;
}

static int loaded_libpython(struct dl_phdr_info *info, size_t size, void *path)
{
    (void)size;
    if (info->dlpi_name && is_libpython(info->dlpi_name)) {
        snprintf(path, PATH_MAX, "%s", info->dlpi_name);
        return 1;
    }
    return 0;
}

/* "Type: message" of the pending Python exception (cleared) */
static void exception_text(char *out, size_t n)
{
    void *type = NULL, *value = NULL, *tb = NULL;
    py.Fetch(&type, &value, &tb);
    void *name = type ? py.GetAttrString(type, "__name__") : NULL;
    void *text = value ? py.Str(value) : NULL;
    const char *a = name ? py.AsUTF8(name) : NULL, *b = text ? py.AsUTF8(text) : NULL;
    snprintf(out, n, "%s: %s", a ? a : "error", b ? b : "");
    py.Clear();                  /* anything the calls above raised */
    py.DecRef(name);
    py.DecRef(text);
    py.DecRef(type);
    py.DecRef(value);
    py.DecRef(tb);
}

/* numpy imports in the running interpreter (the caller holds the GIL), or why not in out */
static int numpy_imports(char *out, size_t n)
{
    void *m = py.ImportModule("numpy");
    if (m) {
        py.DecRef(m);
        return 1;
    }
    exception_text(out, n);
    return 0;
}

/* sys.executable of the running interpreter (the caller holds the GIL), or "" */
static void running_executable(char *out, size_t n)
{
    void *sys = py.ImportModule("sys");
    void *exe = sys ? py.GetAttrString(sys, "executable") : NULL;
    const char *s = exe ? py.AsUTF8(exe) : NULL;
    snprintf(out, n, "%s", s ? s : "");
    py.Clear();
    py.DecRef(exe);
    py.DecRef(sys);
}

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static void *stock;          /* pythonfmu's library, once loaded */
static int started;          /* a Python was loaded here: there is no second try */
static char failure[MSG];    /* why there is no Python, once started */
static char running[MSG];    /* which Python the loader started (none in a Python host) */
static char notice[MSG];     /* a warning for every instance: a setting that is ignored */

/* what start_python found and chose */
struct choice {
    char loaded[PATH_MAX];   /* a libpython this process holds, or "" */
    void *lib;               /* where the C API is looked up (RTLD_DEFAULT is NULL too) */
    int in_process;          /* a libpython is in the process (started or not) */
    int has_named;           /* the user named one (PYTHON_ENV, PYTHON_FILE) */
    char named[PATH_MAX], where[PATH_MAX + 64], exe[PATH_MAX];
};

/* A libpython already in the process: 0 (c->in_process says whether), or -1 with msg. */
static int find_in_process(struct choice *c, char *msg, size_t n)
{
    void *sym = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (sym) {                       /* global: a Python executable, a preloaded libpython */
        c->in_process = 1;
        c->lib = RTLD_DEFAULT;
        Dl_info info;
        if (dladdr(sym, &info) && info.dli_fname && is_libpython(info.dli_fname))
            snprintf(c->loaded, sizeof c->loaded, "%s", info.dli_fname);
    } else if (dl_iterate_phdr(loaded_libpython, c->loaded)) {
        /* loaded with local symbols (by a library that links it): extension modules need them
         * global, as pythonfmu's library does */
        c->lib = dlopen(c->loaded, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
        if (!c->lib) {
            snprintf(msg, n, "this process has loaded %s, which cannot be made global (%s): load a libpython "
                     "with global symbols, or none", c->loaded, dlerror());
            return -1;
        }
        c->in_process = 1;
    }
    const char *missing = c->in_process ? resolve_python(c->lib) : NULL;
    if (missing) {
        snprintf(msg, n, "the Python in this process (%s) lacks %s, which the FMU needs: run it in a CPython "
                 "3.%d to 3.%d", c->loaded[0] ? c->loaded : "the executable", missing, PYTHON_MIN_MINOR,
                 PYTHON_MAX_MINOR);
        return -1;
    }
    return 0;
}

/* The interpreter running in this process (a Python host, or the one the loader of another FMU
 * started) is the FMU's: it must be 3.10 or newer and import numpy. 0, or -1 with msg. */
static int use_running(const struct choice *c, char *msg, size_t n)
{
    started = 1;
    int major = 0, minor = 0;
    sscanf(py.GetVersion(), "%d.%d", &major, &minor);
    char version[64];
    snprintf(version, sizeof version, "%.*s", (int)strcspn(py.GetVersion(), " "), py.GetVersion());
    if (major != 3 || minor < PYTHON_MIN_MINOR) {
        snprintf(msg, n, "this process runs Python %s; the FMU needs Python 3.%d to 3.%d with numpy", version,
                 PYTHON_MIN_MINOR, PYTHON_MAX_MINOR);
        return -1;
    }
    int gil = py.GILState_Ensure();
    char why[600], exe[PATH_MAX];
    int ok = numpy_imports(why, sizeof why);
    running_executable(exe, sizeof exe);
    py.GILState_Release(gil);
    if (!ok) {
        snprintf(msg, n, "this process's Python %s (%s) cannot import numpy (%s): install numpy into it", version,
                 exe[0] ? exe : "the host", why);
        return -1;
    }
    if (c->has_named) {             /* no word where it is the one named (another FMU started it) */
        char named[PATH_MAX] = "";
        if (is_libpython(c->named)) executable_of(c->named, named, sizeof named);
        else format_path(named, sizeof named, "%s", c->named);
        if (!named[0] || !exe[0] || !same_program(named, exe))
            snprintf(notice, sizeof notice, "%s is not used: this process already runs Python %s (%s), and a "
                     "process holds one Python", c->where, version, exe[0] ? exe : "the host");
    }
    return 0;
}

/* The python executable to run: the one of the libpython loaded (not started), else the one
 * named, else the first python3 on PATH. 0 with c->exe and c->where, or -1 with msg. */
static int choose_executable(struct choice *c, char *msg, size_t n)
{
    if (c->in_process) {             /* loaded, not started: its own executable */
        if (!c->loaded[0] || !executable_of(c->loaded, c->exe, sizeof c->exe)) {
            snprintf(msg, n, "this process has loaded a libpython (%s) but not started it, and no python "
                     "executable of it was found beside it; do not preload libpython, or load it from a "
                     "standard installation", c->loaded[0] ? c->loaded : "in the executable");
            return -1;
        }
        snprintf(c->where, sizeof c->where, "the libpython loaded in this process");
    } else if (c->has_named) {
        if (is_libpython(c->named)) {
            if (!executable_of(c->named, c->exe, sizeof c->exe)) {
                snprintf(msg, n, "%s names a libpython without a python executable beside it (in ../bin): "
                         "name the python executable instead", c->where);
                return -1;
            }
        } else if (is_executable(c->named)) {
            snprintf(c->exe, sizeof c->exe, "%s", c->named);
        } else {
            snprintf(msg, n, "%s: no such executable. Name a Python 3.%d to 3.%d with numpy: its python "
                     "executable (a virtual environment's bin/python too) or its libpython",
                     c->where, PYTHON_MIN_MINOR, PYTHON_MAX_MINOR);
            return -1;
        }
    } else if (first_on_path("python3", c->exe, sizeof c->exe)) {
        snprintf(c->where, sizeof c->where, "the first python3 on PATH");
    } else {
        snprintf(msg, n, "no Python found: none runs in this process, %s is not set, resources/%s does not "
                 "exist and there is no python3 on PATH. Install Python 3.%d to 3.%d with numpy, or set %s "
                 "to its python executable", PYTHON_ENV, PYTHON_FILE, PYTHON_MIN_MINOR, PYTHON_MAX_MINOR,
                 PYTHON_ENV);
        return -1;
    }
    return 0;
}

/* What the probe says rules a Python out; 0 with its libpython's path, or -1 with msg. */
static int check_probe(const struct probe *p, const char *who, char *libpython, size_t ln, char *msg, size_t n)
{
    if (p->major != 3 || p->minor < PYTHON_MIN_MINOR) {
        snprintf(msg, n, "%s is too old: the FMU needs Python 3.%d to 3.%d with numpy; choose one with %s", who,
                 PYTHON_MIN_MINOR, PYTHON_MAX_MINOR, PYTHON_ENV);
        return -1;
    }
    if (strcmp(p->shared, "1") != 0) {
        snprintf(msg, n, "%s has no shared libpython (it was built without --enable-shared), which the FMU "
                 "needs to run it; choose another Python with %s", who, PYTHON_ENV);
        return -1;
    }
    if (strcmp(p->gil_disabled, "1") == 0) {
        snprintf(msg, n, "%s is a free-threaded build, which pythonfmu's library does not support; choose a "
                 "Python with the GIL with %s", who, PYTHON_ENV);
        return -1;
    }
    if (!p->instsoname[0] || !format_path(libpython, ln, "%s/%s", p->libdir, p->instsoname) ||
        access(libpython, R_OK) != 0)
        format_path(libpython, ln, "%s/%s", p->libdir, p->ldlibrary);
    if (!libpython[0] || access(libpython, R_OK) != 0) {
        snprintf(msg, n, "%s: its libpython (%s in %s) is missing; install it (on Debian and Ubuntu the "
                 "package libpython3.%d) or choose another Python with %s", who,
                 p->instsoname[0] ? p->instsoname : p->ldlibrary, p->libdir, p->minor, PYTHON_ENV);
        return -1;
    }
    if (strncmp(p->numpy, "numpy ", 6) != 0) {
        snprintf(msg, n, "%s cannot import numpy (%s): install it (%s -m pip install numpy) or choose a Python "
                 "that has it with %s%s", who, p->numpy[0] ? p->numpy + (strncmp(p->numpy, "no numpy: ", 10) ? 0 : 10)
                 : "no answer", p->executable, PYTHON_ENV,
                 getenv("PYTHONPATH") ? " (PYTHONPATH is not used by the FMU)" : "");
        return -1;
    }
    return 0;
}

/* Start the probed Python p, whose libpython is loaded (py), in this process; 0, or -1 with msg. */
static int start_interpreter(const struct probe *p, const char *who, char *msg, size_t n)
{
    started = 1;
    /* as `python -E`: the probe ran it so, and PYTHONHOME or PYTHONPATH meant for another Python
     * would make the start fail (a fatal error ends the process) or import foreign modules */
    *py.IgnoreEnvironmentFlag = 1;
    static wchar_t *program;         /* Python keeps the pointer */
    program = py.DecodeLocale(p->executable, NULL);
    if (program) py.SetProgramName(program);  /* its prefix, and a virtual environment's site-packages */
    py.InitializeEx(0);              /* 0: the host keeps its signal handlers */
    char why[700];
    int ok = numpy_imports(why, sizeof why);
    py.SaveThread();                 /* the GIL is taken by each call (PyGILState_Ensure) */
    if (!ok) {
        snprintf(msg, n, "%s cannot import numpy (%s): install it (%s -m pip install numpy)", who, why,
                 p->executable);
        return -1;
    }
    snprintf(running, sizeof running, "runs in %s", who);
    if (getenv("PYTHONHOME") || getenv("PYTHONPATH"))
        snprintf(notice, sizeof notice, "PYTHONHOME and PYTHONPATH are not used: the FMU runs %s with its own "
                 "prefix and site-packages; to run another Python, set %s", who, PYTHON_ENV);
    else if (p->minor > PYTHON_MAX_MINOR)
        snprintf(notice, sizeof notice, "%s is newer than the Pythons the FMU was tested with (3.%d to 3.%d)", who,
                 PYTHON_MIN_MINOR, PYTHON_MAX_MINOR);
    return 0;
}

/* Put a Python with numpy into the process; 0, or -1 with the message in msg. */
static int start_python(const char *resources, char *msg, size_t n)
{
    static struct choice c;          /* (large: under the lock) */
    memset(&c, 0, sizeof c);
    if (find_in_process(&c, msg, n)) return -1;
    c.has_named = named_python(resources, c.named, sizeof c.named, c.where, sizeof c.where);
    if (c.in_process && py.IsInitialized()) return use_running(&c, msg, n);
    if (choose_executable(&c, msg, n)) return -1;

    static struct probe p;
    char why[700], who[PATH_MAX + 200], libpython[PATH_MAX];
    if (probe_python(c.exe, &p, why, sizeof why)) {
        snprintf(msg, n, "Python %s (%s) cannot be used: %s. Choose another with %s", c.exe, c.where, why,
                 PYTHON_ENV);
        return -1;
    }
    snprintf(who, sizeof who, "Python %d.%d.%d (%s, %s)", p.major, p.minor, p.micro, p.executable, c.where);
    if (check_probe(&p, who, libpython, sizeof libpython, msg, n)) return -1;
    if (c.in_process) {
        char a[PATH_MAX], b[PATH_MAX];
        if (!realpath(c.loaded, a) || !realpath(libpython, b) || strcmp(a, b) != 0) {
            snprintf(msg, n, "this process has loaded %s, which is not the libpython of %s: preload that one, "
                     "or none", c.loaded, who);
            return -1;
        }
    } else {
        started = 1;
        void *lib = dlopen(libpython, RTLD_NOW | RTLD_GLOBAL);     /* global: extension modules need it */
        if (!lib) {
            snprintf(msg, n, "%s: cannot load %s (%s); choose another Python with %s", who, libpython, dlerror(),
                     PYTHON_ENV);
            return -1;
        }
        const char *missing = resolve_python(lib);
        if (missing) {
            snprintf(msg, n, "%s: %s lacks %s; choose another Python with %s", who, libpython, missing,
                     PYTHON_ENV);
            return -1;
        }
    }
    return start_interpreter(&p, who, msg, n);
}

static void *open_stock(bind_fn *bind, char *msg, size_t n)
{
    Dl_info self;
    char path[PATH_MAX];
    if (!dladdr((void *)open_stock, &self) || !self.dli_fname) {
        snprintf(msg, n, "cannot find the folder of the FMU's binary");
        return NULL;
    }
    const char *slash = strrchr(self.dli_fname, '/');
    if (!format_path(path, sizeof path, "%.*s%s", slash ? (int)(slash - self.dli_fname + 1) : 0, self.dli_fname,
                     STOCK_LIBRARY)) {
        snprintf(msg, n, "the folder of the FMU's binary (%s) is too long a path: unpack the FMU closer to /",
                 self.dli_fname);
        return NULL;
    }
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        snprintf(msg, n, "cannot load pythonfmu's library %s (%s): unpack the whole FMU again", path, dlerror());
        return NULL;
    }
    const char *missing = bind(lib);
    if (missing) {
        snprintf(msg, n, "pythonfmu's library %s lacks %s: unpack the whole FMU again", path, missing);
        return NULL;
    }
    return lib;
}

/* a Python runs in this process (a Python host, or one the loader of another FMU started) */
static int python_running(void)
{
    int (*is_initialized)(void);
    *(void **)&is_initialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    return is_initialized && is_initialized();
}

/* start_python, once per process however many FMUs start at once. Each FMU carries its own copy
 * of the loader, with its own statics and lock: FMUs instantiated at once in several threads
 * would each start the interpreter. Until one runs, the copies serialise on the lock they all
 * share, stderr's (held for the start alone, once per process; no Python thread exists then
 * that could wait for it). A copy that waited finds the Python running and uses it. */
static int start_python_once(const char *resources, char *msg, size_t n)
{
    if (!python_running()) {
        flockfile(stderr);
        if (!python_running()) {
            int rc = start_python(resources, msg, n);
            funlockfile(stderr);
            return rc;
        }
        funlockfile(stderr);         /* another FMU's loader started it meanwhile */
    }
    return start_python(resources, msg, n);
}

void *load_pythonfmu(const char *resources, bind_fn *bind, log_fn *log, void *host, int verbose)
{
    char msg[MSG] = "";
    /* pythonfmu's library reads its module's name there, and crashes the host without it */
    char module[PATH_MAX];
    if (!resources || !format_path(module, sizeof module, "%s/slavemodule.txt", resources) ||
        access(module, R_OK) != 0) {
        snprintf(msg, sizeof msg, "camless-fmu: the FMU's resources (%s) lack slavemodule.txt: give the location "
                 "of the resources folder of the whole unpacked FMU", resources ? resources : "none given");
        log(host, LOG_ERROR, msg);
        return NULL;
    }
    pthread_mutex_lock(&lock);
    if (!stock && !failure[0]) {
        if (start_python_once(resources, msg, sizeof msg) == 0)
            stock = open_stock(bind, msg, sizeof msg);
        if (!stock && started)      /* a Python was loaded or started: the outcome is final */
            snprintf(failure, sizeof failure, "%s", msg);
    }
    void *out = stock;
    if (failure[0]) snprintf(msg, sizeof msg, "%s", failure);
    pthread_mutex_unlock(&lock);
    if (!out) {
        char text[MSG + 32];
        snprintf(text, sizeof text, "camless-fmu: %s", msg);
        log(host, LOG_ERROR, text);
        return NULL;
    }
    if (notice[0]) {
        char text[MSG + 32];
        snprintf(text, sizeof text, "camless-fmu: %s", notice);
        log(host, LOG_WARNING, text);
    }
    if (verbose && running[0]) {
        char text[MSG + 32];
        snprintf(text, sizeof text, "camless-fmu: the FMU %s", running);
        log(host, LOG_OK, text);
    }
    return out;
}
void *library_symbol(void *library, const char *name)
{
    return dlsym(library, name);
}

char *path_from_uri(const char *uri)
{
    if (!uri) return NULL;
    const char *s = uri;
    if (strncmp(s, "file://", 7) == 0) {
        s += 7;
        if (strncmp(s, "localhost/", 10) == 0) s += 9;
    } else if (strncmp(s, "file:", 5) == 0) {
        s += 5;
    }
    char *out = malloc(strlen(s) + 1), *o = out;
    if (!out) return NULL;
    for (; *s; s++) {
        if (s[0] == '%' && isxdigit((unsigned char)s[1]) && isxdigit((unsigned char)s[2])) {
            char hex[3] = {s[1], s[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            s += 2;
        } else {
            *o++ = *s;
        }
    }
    *o = '\0';
    size_t len = strlen(out);
    while (len > 1 && out[len - 1] == '/') out[--len] = '\0';
    return out;
}
