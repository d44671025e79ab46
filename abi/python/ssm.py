"""ctypes bindings for libssm.so, the flat C API of ssmkit (include/ssm/ssm.h).

Every C function has a binding here with the same name (without the ssm_ prefix for the
Pythonic wrappers). Failures raise SsmError carrying the status and the library's message.

The library is found through $SSM_LIBRARY, else build/lib/libssm.so next to this source tree,
else the system loader's search path (libssm.so.1).
"""
import ctypes
import os

_here = os.path.dirname(os.path.abspath(__file__))


def _load():
    candidates = []
    if os.environ.get("SSM_LIBRARY"):
        candidates.append(os.environ["SSM_LIBRARY"])
    candidates.append(os.path.join(_here, "..", "..", "build", "lib", "libssm.so"))
    candidates.append("libssm.so.1")
    errors = []
    for path in candidates:
        try:
            return ctypes.CDLL(path)
        except OSError as error:
            errors.append(f"{path}: {error}")
    raise OSError("cannot load libssm: " + "; ".join(errors))


lib = _load()

# ---- status --------------------------------------------------------------------------------
ssm_status = ctypes.c_int
STATUS_NAMES = {}  # filled below from ssm_status_name, the single source of truth

lib.ssm_version.restype = ctypes.c_uint32
lib.ssm_version.argtypes = []
lib.ssm_version_string.restype = ctypes.c_char_p
lib.ssm_version_string.argtypes = []
lib.ssm_status_name.restype = ctypes.c_char_p
lib.ssm_status_name.argtypes = [ssm_status]
lib.ssm_status_str.restype = ctypes.c_char_p
lib.ssm_status_str.argtypes = [ssm_status]
lib.ssm_last_error.restype = ctypes.c_char_p
lib.ssm_last_error.argtypes = [ctypes.c_void_p]

OK = 0
STATUS_COUNT = 19  # SSM_STATUS_COUNT; tests check it against the header and the library
for _code in range(STATUS_COUNT):
    _name = lib.ssm_status_name(_code).decode()
    STATUS_NAMES[_code] = _name
    globals()[_name[len("SSM_"):]] = _code  # e.g. ssm.ERROR_MALFORMED


class SsmError(Exception):
    """A failed ssm_* call: .status (int), .name ("SSM_ERROR_..."), .message (what was wrong)."""

    def __init__(self, status, message):
        self.status = status
        self.name = status_name(status)
        self.message = message
        super().__init__(f"{self.name}: {message}")


def version():
    return lib.ssm_version()


def version_string():
    return lib.ssm_version_string().decode()


def status_name(status):
    return lib.ssm_status_name(status).decode()


def status_str(status):
    return lib.ssm_status_str(status).decode()


def last_error(context=None):
    handle = context.handle if isinstance(context, Context) else context
    return lib.ssm_last_error(handle).decode()


def _check(status, context=None):
    if status != OK:
        raise SsmError(status, last_error(context))


# ---- logging -------------------------------------------------------------------------------
LOG_DEBUG, LOG_INFO, LOG_WARNING, LOG_ERROR, LOG_OFF = range(5)
LOG_FN = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p)


# ---- context -------------------------------------------------------------------------------
class ContextOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("arena_bytes", ctypes.c_size_t),
        ("log_callback", LOG_FN),
        ("log_user", ctypes.c_void_p),
        ("log_level", ctypes.c_int),
        ("thread_count", ctypes.c_uint32),
    ]


class MemoryUsage(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("block_bytes", ctypes.c_size_t),
        ("arena_capacity", ctypes.c_size_t),
        ("arena_used", ctypes.c_size_t),
        ("arena_high_water", ctypes.c_size_t),
    ]


lib.ssm_context_options_default.restype = ssm_status
lib.ssm_context_options_default.argtypes = [ctypes.POINTER(ContextOptions)]
lib.ssm_context_memory_required.restype = ssm_status
lib.ssm_context_memory_required.argtypes = [ctypes.POINTER(ContextOptions),
                                            ctypes.POINTER(ctypes.c_size_t)]
lib.ssm_context_create.restype = ssm_status
lib.ssm_context_create.argtypes = [ctypes.c_void_p, ctypes.c_size_t,
                                   ctypes.POINTER(ContextOptions),
                                   ctypes.POINTER(ctypes.c_void_p)]
lib.ssm_context_destroy.restype = ssm_status
lib.ssm_context_destroy.argtypes = [ctypes.c_void_p]
lib.ssm_clear_error.restype = ssm_status
lib.ssm_clear_error.argtypes = [ctypes.c_void_p]
lib.ssm_context_memory_usage.restype = ssm_status
lib.ssm_context_memory_usage.argtypes = [ctypes.c_void_p, ctypes.POINTER(MemoryUsage)]
lib.ssm_context_set_log_callback.restype = ssm_status
lib.ssm_context_set_log_callback.argtypes = [ctypes.c_void_p, LOG_FN, ctypes.c_void_p,
                                             ctypes.c_int]
lib.ssm_crc32c.restype = ssm_status
lib.ssm_crc32c.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint32,
                           ctypes.POINTER(ctypes.c_uint32)]


def context_options_default():
    options = ContextOptions()
    _check(lib.ssm_context_options_default(ctypes.byref(options)))
    return options


def context_memory_required(options=None):
    size = ctypes.c_size_t(0)
    _check(lib.ssm_context_memory_required(ctypes.byref(options) if options else None,
                                           ctypes.byref(size)))
    return size.value


def crc32c(data, crc=0):
    buffer = bytes(data)
    out = ctypes.c_uint32(0)
    _check(lib.ssm_crc32c(buffer, len(buffer), crc, ctypes.byref(out)))
    return out.value


class Context:
    """An ssm_context in a Python-owned memory block. Use as a context manager, or call close().

    log: optional callable(level:int, message:str), called synchronously."""

    def __init__(self, arena_bytes=None, log=None, log_level=LOG_WARNING, thread_count=0):
        options = context_options_default()
        if arena_bytes is not None:
            options.arena_bytes = arena_bytes
        self._log = None
        if log is not None:
            # Keep the ctypes callback alive as long as the context: the library holds it.
            self._log = LOG_FN(lambda _user, level, message: log(level, message.decode()))
            options.log_callback = self._log
        options.log_level = log_level
        options.thread_count = thread_count
        size = context_memory_required(options)
        self._block = ctypes.create_string_buffer(size)
        handle = ctypes.c_void_p()
        _check(lib.ssm_context_create(self._block, size, ctypes.byref(options),
                                      ctypes.byref(handle)))
        self.handle = handle.value

    def memory_usage(self):
        usage = MemoryUsage(struct_size=ctypes.sizeof(MemoryUsage))
        _check(lib.ssm_context_memory_usage(self.handle, ctypes.byref(usage)), self)
        return usage

    def set_log_callback(self, log, level=LOG_WARNING):
        callback = LOG_FN(lambda _user, lvl, msg: log(lvl, msg.decode())) if log else LOG_FN()
        # The old callback stays installed (and alive) if the call fails.
        _check(lib.ssm_context_set_log_callback(self.handle, callback, None, level), self)
        self._log = callback

    def last_error(self):
        return last_error(self)

    def clear_error(self):
        _check(lib.ssm_clear_error(self.handle), self)

    def close(self):
        if self.handle is not None:
            _check(lib.ssm_context_destroy(self.handle))
            self.handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        if getattr(self, "handle", None) is not None:
            lib.ssm_context_destroy(self.handle)
