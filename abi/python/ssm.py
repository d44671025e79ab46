"""ctypes bindings for libssm.so, the flat C API of ssmkit (include/ssm/ssm.h).

Arrays are numpy arrays, passed without a copy where the C API allows it:
- Inputs take any array-like of the documented shape: points, vertices, origins and directions
  (N, 3); triangles (T, 3) vertex ids; weights, ids and region-of-interest masks 1-D. An input
  that already is a C-contiguous numpy array of the C type (float32 coordinates and weights,
  uint32 ids, uint8 or bool masks) is handed to C as it is: its own buffer, no copy (a flat
  float32 buffer of x y z triples becomes one through .reshape(-1, 3), a view). Anything else
  (lists, float64, strided views) is converted once with numpy.ascontiguousarray. A wrong shape
  is a ValueError naming the argument ("points: expected shape (N, 3), got (5, 2)"); ids must
  be integers in the uint32 range (floats are refused, never truncated). ctypes releases the
  GIL during a call: another thread must not change an input that is read in place meanwhile.
- Outputs are numpy arrays the binding allocates and C fills in place: Model.instance() is an
  (m, 3) float32 array, Scene.closest_points() gives (N, 3) points, (N,) triangle ids (uint32)
  and (N,) distances, and so on. Results of several arrays are named tuples.
- Model.mean(), modes(), variances(), triangles() and regions() are read-only views into the
  model's bytes (the library's own arrays, ssm_model_info), not copies; they stay valid after
  close(). Structs (options, reports, results) are the ctypes structs of the header.
- c_pointer(array) gives the ctypes pointer of such an array for calls through `lib` directly.

Every C function has a binding here with the same name (without the ssm_ prefix for the
Pythonic wrappers). Failures raise SsmError carrying the status and the library's message.

The library is found through $SSM_LIBRARY, else the path `cmake --install` wrote below (an
installed copy of this module), else build/lib/libssm.so next to this source tree, else the
system loader's search path (libssm.so.1).
"""
import collections
import ctypes
import os

import numpy as np

_here = os.path.dirname(os.path.abspath(__file__))
# Replaced by the installed library's absolute path when `cmake --install` copies this module.
_INSTALLED_LIBRARY = None


def _load():
    candidates = []
    if os.environ.get("SSM_LIBRARY"):
        candidates.append(os.environ["SSM_LIBRARY"])
    if _INSTALLED_LIBRARY:
        candidates.append(_INSTALLED_LIBRARY)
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
STATUS_COUNT = 20  # SSM_STATUS_COUNT; tests check it against the header and the library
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
        # Refusals of a handle (stale, made up, in use by another thread) are recorded on the
        # calling thread, not on the context.
        on_thread = status in (ERROR_INVALID_HANDLE, ERROR_BUSY)
        raise SsmError(status, last_error(None if on_thread else context))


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
    """CRC-32C of the bytes of `data`: bytes, bytearray, memoryview or a numpy array (its
    buffer, read in place), or a sequence of byte values."""
    buffer = _byte_array(data)
    out = ctypes.c_uint32(0)
    _check(lib.ssm_crc32c(buffer.ctypes.data_as(ctypes.c_void_p), buffer.size, crc,
                          ctypes.byref(out)))
    return out.value


class Context:
    """An ssm_context in a Python-owned memory block. Use as a context manager, or call close().

    log: optional callable(level:int, message:str), called synchronously.
    thread_count: worker threads for batch queries and Model.fit_surface, the caller's included
    (0 = all cores)."""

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


# ---- arrays: numpy in, numpy out (see the module docstring) ---------------------------------
_C_TYPES = {np.dtype(np.float32): ctypes.c_float, np.dtype(np.float64): ctypes.c_double,
            np.dtype(np.uint32): ctypes.c_uint32, np.dtype(np.uint8): ctypes.c_uint8}
_UINT32_MAX = 0xFFFFFFFF


def c_pointer(array):
    """The ctypes pointer to the buffer of a C-contiguous numpy array of float32, float64, uint32
    or uint8 (POINTER(c_float), ...), for calls through `lib`; it keeps the array alive."""
    if not isinstance(array, np.ndarray) or array.dtype not in _C_TYPES:
        raise TypeError("c_pointer: expected a numpy array of float32, float64, uint32 or uint8, "
                        f"got {getattr(array, 'dtype', type(array).__name__)}")
    if not array.flags.c_contiguous:
        raise ValueError("c_pointer: the array is not C-contiguous")
    return array.ctypes.data_as(ctypes.POINTER(_C_TYPES[array.dtype]))


def _optional_pointer(array):
    return None if array is None else c_pointer(array)


def _shape_text(shape):
    parts = [str(size) for size in shape]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def _check_shape(name, array, shape):
    """shape: sizes, a str for a size that is free ("N")."""
    if array.ndim != len(shape) or any(not isinstance(want, str) and got != want
                                       for got, want in zip(array.shape, shape)):
        raise ValueError(f"{name}: expected shape {_shape_text(shape)}, "
                         f"got {_shape_text(array.shape)}")


def _numbers(name, value):
    try:
        array = value if isinstance(value, np.ndarray) else np.asarray(value)
    except ValueError as error:  # e.g. rows of different lengths
        raise ValueError(f"{name}: {error}") from None
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{name}: expected numbers, got an array of {array.dtype}")
    return array


def _floats(name, value, shape):
    """value as a C-contiguous float32 array of `shape`: value itself when it already is one."""
    array = _numbers(name, value)
    _check_shape(name, array, shape)
    if array.dtype == np.float32 and array.flags.c_contiguous:
        return array
    return np.ascontiguousarray(array, dtype=np.float32)


def _ids(name, value, shape):
    """value as a C-contiguous uint32 array of `shape`: value itself when it already is one.
    Integers only, in the uint32 range: a float id is refused, never truncated."""
    array = _numbers(name, value)
    _check_shape(name, array, shape)
    if array.dtype == np.uint32 and array.flags.c_contiguous:
        return array
    if array.dtype.kind == "f":
        raise ValueError(f"{name}: expected integer ids, got {array.dtype} "
                         "(convert with .astype(numpy.uint32) if the values are whole)")
    if array.size and (array.min() < 0 or array.max() > _UINT32_MAX):
        raise ValueError(f"{name}: ids must be in [0, {_UINT32_MAX}], got values in "
                         f"[{array.min()}, {array.max()}]")
    return np.ascontiguousarray(array, dtype=np.uint32)


def _mask(name, value, shape):
    """value as a C-contiguous uint8 array of `shape`, nonzero = selected: value itself (or, for
    bool, a uint8 view of it) when it is C-contiguous uint8 or bool."""
    array = _numbers(name, value)
    _check_shape(name, array, shape)
    if array.flags.c_contiguous and array.dtype in (np.uint8, np.bool_):
        return array.view(np.uint8)
    # != 0, not a cast: 256 or 0.5 must stay "selected".
    return np.ascontiguousarray(array != 0).view(np.uint8)


def _byte_array(data):
    """The bytes of a buffer (bytes, bytearray, memoryview, numpy array) as a 1-D uint8 array over
    the same memory when it is contiguous; other data (e.g. a list of byte values) via bytes()."""
    try:
        view = memoryview(data)
    except TypeError:
        view = memoryview(bytes(data))
    if not view.c_contiguous:
        view = memoryview(view.tobytes())
    return np.frombuffer(view.cast("B") if view.ndim != 1 or view.format != "B" else view,
                         dtype=np.uint8)


def _aligned_copy(data, alignment=64):
    """A read-only copy of the bytes of `data` whose first byte is `alignment`-aligned."""
    source = _byte_array(data)
    raw = np.empty(source.size + alignment, dtype=np.uint8)
    start = -raw.ctypes.data % alignment
    block = raw[start:start + source.size]
    block[:] = source
    block.flags.writeable = False
    return block


# ---- query engine: scenes, closest points, rays, thickness, surface distance ------------------
INVALID_ID = 0xFFFFFFFF
BUILD_QUALITY_LOW, BUILD_QUALITY_MEDIUM, BUILD_QUALITY_HIGH = range(3)

_float_p = ctypes.POINTER(ctypes.c_float)
_uint32_p = ctypes.POINTER(ctypes.c_uint32)
_size_p = ctypes.POINTER(ctypes.c_size_t)


class SceneOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("build_quality", ctypes.c_int),
        ("memory_budget_bytes", ctypes.c_size_t),
        ("max_hits_per_ray", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("ring_certificates", ctypes.c_uint32),
    ]


class SceneMemory(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("arena_bytes", ctypes.c_size_t),
        ("embree_steady_bytes", ctypes.c_size_t),
        ("embree_peak_bytes", ctypes.c_size_t),
    ]


class SceneInfo(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("vertex_count", ctypes.c_uint32),
        ("triangle_count", ctypes.c_uint32),
        ("closed", ctypes.c_int),
        ("boundary_edge_count", ctypes.c_uint32),
        ("surface_area", ctypes.c_double),
        ("arena_bytes", ctypes.c_size_t),
        ("embree_bytes", ctypes.c_size_t),
        ("embree_peak_bytes", ctypes.c_size_t),
    ]


class DistanceSummary(ctypes.Structure):
    _fields_ = [
        ("mean", ctypes.c_double),
        ("median", ctypes.c_double),
        ("rms", ctypes.c_double),
        ("max", ctypes.c_double),
        ("area", ctypes.c_double),
        ("fraction_above_2mm", ctypes.c_double),
        ("fraction_above_3mm", ctypes.c_double),
        ("fraction_above_4mm", ctypes.c_double),
        ("vertex_count", ctypes.c_uint32),
    ]


class SurfaceDistanceReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("a_to_b", DistanceSummary),
        ("b_to_a", DistanceSummary),
        ("average_symmetric", ctypes.c_double),
        ("rms_symmetric", ctypes.c_double),
        ("max_symmetric", ctypes.c_double),
        ("squared_symmetric", ctypes.c_double),
    ]


lib.ssm_scene_options_default.restype = ssm_status
lib.ssm_scene_options_default.argtypes = [ctypes.POINTER(SceneOptions)]
lib.ssm_scene_memory_required.restype = ssm_status
lib.ssm_scene_memory_required.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32,
                                          ctypes.POINTER(SceneOptions),
                                          ctypes.POINTER(SceneMemory)]
lib.ssm_scene_create.restype = ssm_status
lib.ssm_scene_create.argtypes = [ctypes.c_void_p, _float_p, ctypes.c_uint32, _uint32_p,
                                 ctypes.c_uint32, ctypes.POINTER(SceneOptions),
                                 ctypes.POINTER(ctypes.c_void_p)]
lib.ssm_scene_destroy.restype = ssm_status
lib.ssm_scene_destroy.argtypes = [ctypes.c_void_p]
lib.ssm_scene_get_info.restype = ssm_status
lib.ssm_scene_get_info.argtypes = [ctypes.c_void_p, ctypes.POINTER(SceneInfo)]
lib.ssm_scene_closest_points.restype = ssm_status
lib.ssm_scene_closest_points.argtypes = [ctypes.c_void_p, _float_p, ctypes.c_size_t,
                                         ctypes.c_float, ctypes.c_int, _float_p, _uint32_p,
                                         _float_p, _float_p]
lib.ssm_scene_first_hits.restype = ssm_status
lib.ssm_scene_first_hits.argtypes = [ctypes.c_void_p, _float_p, _float_p, ctypes.c_size_t,
                                     ctypes.c_float, _float_p, _uint32_p, _float_p, _float_p]
lib.ssm_scene_thickness.restype = ssm_status
lib.ssm_scene_thickness.argtypes = [ctypes.c_void_p, _float_p, _float_p, ctypes.c_size_t,
                                    _float_p, _uint32_p, _size_p]
lib.ssm_scene_all_hits.restype = ssm_status
lib.ssm_scene_all_hits.argtypes = [ctypes.c_void_p, _float_p, _float_p, _float_p, _uint32_p,
                                   ctypes.c_size_t, _size_p]
lib.ssm_surface_distance.restype = ssm_status
lib.ssm_surface_distance.argtypes = [ctypes.c_void_p, ctypes.c_void_p,
                                     ctypes.POINTER(ctypes.c_uint8),
                                     ctypes.POINTER(ctypes.c_uint8), _float_p, _float_p,
                                     ctypes.POINTER(SurfaceDistanceReport)]


def scene_options_default():
    options = SceneOptions()
    _check(lib.ssm_scene_options_default(ctypes.byref(options)))
    return options


ClosestPoints = collections.namedtuple("ClosestPoints",
                                       "points triangles barycentrics distances")
ClosestPoints.__doc__ = """Scene.closest_points(): (N, 3) float32 points, (N,) uint32 triangle ids
(INVALID_ID beyond max_distance), (N, 3) float32 barycentrics, (N,) float32 distances."""
FirstHits = collections.namedtuple("FirstHits", "t triangles barycentrics points")
FirstHits.__doc__ = """Scene.first_hits(): (N,) float32 t (inf on a miss), (N,) uint32
triangle ids, (N, 3) float32 barycentrics and (N, 3) float32 points (NaN on a miss)."""
Thickness = collections.namedtuple("Thickness", "thickness crossings unresolved")
Thickness.__doc__ = """Scene.thickness(): (N,) float32 lengths inside, (N,) uint32 crossings,
and the number of unresolved rays (int)."""
AllHits = collections.namedtuple("AllHits", "t triangles")
AllHits.__doc__ = """Scene.all_hits(): (K,) float32 t and (K,) uint32 triangle ids, by t."""
SurfaceDistance = collections.namedtuple("SurfaceDistance", "report per_vertex_a per_vertex_b")
SurfaceDistance.__doc__ = """surface_distance(): the SurfaceDistanceReport and one float32
distance per vertex of a and of b (NaN outside the ROI)."""


def _rays(origins, directions):
    origins = _floats("origins", origins, ("N", 3))
    directions = _floats("directions", directions, (len(origins), 3))
    return origins, directions


class Scene:
    """A query scene over a triangle mesh, owned by a Context (destroyed with it at the latest).

    vertices: (V, 3) coordinates, triangles: (T, 3) vertex ids (counter-clockwise seen from
    outside). The library copies both; float32 / uint32 C-contiguous arrays are read in place,
    without a copy on this side either. Results are numpy arrays (see the module docstring)."""

    def __init__(self, context, vertices, triangles, options=None):
        self.context = context
        vertex_array = _floats("vertices", vertices, ("V", 3))
        triangle_array = _ids("triangles", triangles, ("T", 3))
        for name, array in (("vertices", vertex_array), ("triangles", triangle_array)):
            if len(array) > _UINT32_MAX:
                raise ValueError(f"{name}: {len(array)} rows, the C API counts in uint32")
        handle = ctypes.c_void_p()
        _check(lib.ssm_scene_create(context.handle, c_pointer(vertex_array), len(vertex_array),
                                    c_pointer(triangle_array), len(triangle_array),
                                    ctypes.byref(options) if options else None,
                                    ctypes.byref(handle)), context)
        self.handle = handle.value
        self.vertex_count = len(vertex_array)

    def info(self):
        info = SceneInfo(struct_size=ctypes.sizeof(SceneInfo))
        _check(lib.ssm_scene_get_info(self.handle, ctypes.byref(info)), self.context)
        return info

    def closest_points(self, points, max_distance=float("inf"), signed=False):
        """The closest surface point to each of the (N, 3) `points` -> ClosestPoints."""
        points = _floats("points", points, ("N", 3))
        n = len(points)
        out = ClosestPoints(np.empty((n, 3), np.float32), np.empty(n, np.uint32),
                            np.empty((n, 3), np.float32), np.empty(n, np.float32))
        _check(lib.ssm_scene_closest_points(self.handle, c_pointer(points), n, max_distance,
                                            1 if signed else 0, *map(c_pointer, out)),
               self.context)
        return out

    def first_hits(self, origins, directions, t_far=float("inf")):
        """The first hit of each ray, (N, 3) origins and directions -> FirstHits."""
        origins, directions = _rays(origins, directions)
        n = len(origins)
        out = FirstHits(np.empty(n, np.float32), np.empty(n, np.uint32),
                        np.empty((n, 3), np.float32), np.empty((n, 3), np.float32))
        _check(lib.ssm_scene_first_hits(self.handle, c_pointer(origins), c_pointer(directions),
                                        n, t_far, *map(c_pointer, out)), self.context)
        return out

    def thickness(self, origins, directions):
        """The length inside the closed mesh along each ray -> Thickness."""
        origins, directions = _rays(origins, directions)
        n = len(origins)
        thickness, crossings = np.empty(n, np.float32), np.empty(n, np.uint32)
        unresolved = ctypes.c_size_t(0)
        _check(lib.ssm_scene_thickness(self.handle, c_pointer(origins), c_pointer(directions), n,
                                       c_pointer(thickness), c_pointer(crossings),
                                       ctypes.byref(unresolved)), self.context)
        return Thickness(thickness, crossings, unresolved.value)

    def all_hits(self, origin, direction, capacity=256):
        """Every crossing of one ray, origin and direction of shape (3,) -> AllHits (views of the
        first hits of `capacity`-long arrays)."""
        origin = _floats("origin", origin, (3,))
        direction = _floats("direction", direction, (3,))
        t, triangles = np.empty(capacity, np.float32), np.empty(capacity, np.uint32)
        count = ctypes.c_size_t(0)
        _check(lib.ssm_scene_all_hits(self.handle, c_pointer(origin), c_pointer(direction),
                                      c_pointer(t), c_pointer(triangles), capacity,
                                      ctypes.byref(count)), self.context)
        return AllHits(t[:count.value], triangles[:count.value])

    def thickness_image(self, camera):
        """The thickness image of the closed mesh seen by `camera` -> XrayImage."""
        image = np.empty((camera.height, camera.width), np.float32)
        report = XrayImageReport(struct_size=ctypes.sizeof(XrayImageReport))
        _check(lib.ssm_scene_thickness_image(self.handle, ctypes.byref(camera), c_pointer(image),
                                             image.size, ctypes.byref(report)), self.context)
        return XrayImage(image, report)

    def silhouette_image(self, camera):
        """The silhouette (first hit per pixel) of any mesh seen by `camera` -> XrayImage."""
        mask = np.empty((camera.height, camera.width), np.uint8)
        report = XrayImageReport(struct_size=ctypes.sizeof(XrayImageReport))
        _check(lib.ssm_scene_silhouette_image(self.handle, ctypes.byref(camera), c_pointer(mask),
                                              mask.size, ctypes.byref(report)), self.context)
        return XrayImage(mask, report)

    def close(self):
        if self.handle is not None:
            if self.context.handle is not None:
                _check(lib.ssm_scene_destroy(self.handle))
            self.handle = None


def surface_distance(a, b, roi_a=None, roi_b=None):
    """The surface distance between scenes a and b -> SurfaceDistance. roi_a / roi_b: one flag
    per vertex of a / b (nonzero = sampled; uint8 or bool arrays are read in place), or None."""
    report = SurfaceDistanceReport(struct_size=ctypes.sizeof(SurfaceDistanceReport))
    # The C call reads one byte per vertex without a count: the lengths are checked here.
    mask_a = None if roi_a is None else _mask("roi_a", roi_a, (a.vertex_count,))
    mask_b = None if roi_b is None else _mask("roi_b", roi_b, (b.vertex_count,))
    per_a, per_b = np.empty(a.vertex_count, np.float32), np.empty(b.vertex_count, np.float32)
    _check(lib.ssm_surface_distance(a.handle, b.handle, _optional_pointer(mask_a),
                                    _optional_pointer(mask_b), c_pointer(per_a), c_pointer(per_b),
                                    ctypes.byref(report)), a.context)
    return SurfaceDistance(report, per_a, per_b)


# ---- X-ray projections (ssm_camera_*, ssm_scene_*_image; docs/xray.md) ----------------------
class Camera(ctypes.Structure):
    """The cone-beam camera: source, detector_origin (centre of pixel (0, 0)), unit axes axis_u
    (along a row) and axis_v (down a column), pixel_size, width x height pixels."""
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("source", ctypes.c_double * 3),
        ("detector_origin", ctypes.c_double * 3),
        ("axis_u", ctypes.c_double * 3),
        ("axis_v", ctypes.c_double * 3),
        ("pixel_size", ctypes.c_double * 2),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
    ]


class CalibrationOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("max_iterations", ctypes.c_uint32),
        ("tolerance", ctypes.c_double),
        ("max_rms_pixels", ctypes.c_double),
    ]


class CalibrationReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("dlt_rms_pixels", ctypes.c_double),
        ("rms_pixels", ctypes.c_double),
        ("max_error_pixels", ctypes.c_double),
        ("skew", ctypes.c_double),
        ("iterations", ctypes.c_uint32),
    ]


class XrayImageReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("covered", ctypes.c_size_t),
        ("unresolved", ctypes.c_size_t),
        ("overflowed", ctypes.c_size_t),
    ]


_double_p = ctypes.POINTER(ctypes.c_double)
lib.ssm_camera_default.restype = ssm_status
lib.ssm_camera_default.argtypes = [ctypes.POINTER(Camera)]
lib.ssm_camera_project.restype = ssm_status
lib.ssm_camera_project.argtypes = [ctypes.c_void_p, ctypes.POINTER(Camera), _double_p,
                                   ctypes.c_size_t, _double_p, _size_p]
lib.ssm_calibration_options_default.restype = ssm_status
lib.ssm_calibration_options_default.argtypes = [ctypes.POINTER(CalibrationOptions)]
lib.ssm_camera_calibrate.restype = ssm_status
lib.ssm_camera_calibrate.argtypes = [ctypes.c_void_p, _double_p, _double_p, ctypes.c_size_t,
                                     ctypes.POINTER(Camera), ctypes.POINTER(CalibrationOptions),
                                     ctypes.POINTER(Camera), ctypes.POINTER(CalibrationReport)]
lib.ssm_scene_thickness_image.restype = ssm_status
lib.ssm_scene_thickness_image.argtypes = [ctypes.c_void_p, ctypes.POINTER(Camera), _float_p,
                                          ctypes.c_size_t, ctypes.POINTER(XrayImageReport)]
lib.ssm_scene_silhouette_image.restype = ssm_status
lib.ssm_scene_silhouette_image.argtypes = [ctypes.c_void_p, ctypes.POINTER(Camera),
                                           ctypes.POINTER(ctypes.c_uint8), ctypes.c_size_t,
                                           ctypes.POINTER(XrayImageReport)]


def _doubles(name, value, shape):
    array = _numbers(name, value)
    _check_shape(name, array, shape)
    return np.ascontiguousarray(array, dtype=np.float64)


def camera_default(**fields):
    """A Camera with the library's defaults, then `fields` set (source=(x, y, z), width=...)."""
    camera = Camera()
    _check(lib.ssm_camera_default(ctypes.byref(camera)))
    for name, value in fields.items():
        if not hasattr(camera, name) or name == "struct_size":
            raise ValueError(f"camera_default: no camera field {name!r}")
        if isinstance(getattr(camera, name), ctypes.Array):
            getattr(camera, name)[:] = [float(x) for x in value]
        else:
            setattr(camera, name, value)
    return camera


def calibration_options_default():
    options = CalibrationOptions()
    _check(lib.ssm_calibration_options_default(ctypes.byref(options)))
    return options


CameraProjection = collections.namedtuple("CameraProjection", "pixels behind")
CameraProjection.__doc__ = """project(): (N, 2) float64 pixel coordinates (NaN for points not
in front of the source) and how many points were not (int)."""
Calibration = collections.namedtuple("Calibration", "camera report")
Calibration.__doc__ = """calibrate_camera(): the calibrated Camera and its CalibrationReport."""


def project(context, camera, points):
    """The pixel coordinates of (N, 3) points seen by `camera` -> CameraProjection."""
    points = _doubles("points", points, ("N", 3))
    pixels = np.empty((len(points), 2), np.float64)
    behind = ctypes.c_size_t(0)
    _check(lib.ssm_camera_project(context.handle, ctypes.byref(camera), c_pointer(points),
                                  len(points), c_pointer(pixels), ctypes.byref(behind)), context)
    return CameraProjection(pixels, behind.value)


def calibrate_camera(context, points, pixels, detector, options=None):
    """A camera from (N, 3) markers and their (N, 2) images; `detector` gives the pixel size
    and count -> Calibration."""
    points = _doubles("points", points, ("N", 3))
    pixels = _doubles("pixels", pixels, (len(points), 2))
    camera = Camera(struct_size=ctypes.sizeof(Camera))
    report = CalibrationReport(struct_size=ctypes.sizeof(CalibrationReport))
    _check(lib.ssm_camera_calibrate(context.handle, c_pointer(points), c_pointer(pixels),
                                    len(points), ctypes.byref(detector),
                                    ctypes.byref(options) if options else None,
                                    ctypes.byref(camera), ctypes.byref(report)), context)
    return Calibration(camera, report)


XrayImage = collections.namedtuple("XrayImage", "image report")
XrayImage.__doc__ = """Scene.thickness_image() / silhouette_image(): the (height, width) image
(float32 lengths, or uint8 0/1) and its XrayImageReport."""


# ---- DRRs of volumes and Canny edges (ssm_volume_drr, ssm_canny_edges; docs/xray.md) ---------
VOLUME_ATTENUATION, VOLUME_HOUNSFIELD = 0, 1


class Volume(ctypes.Structure):
    """A CT volume on the caller's grid: values x fastest; voxel (i, j, k) at origin
    + i spacing[0] axes[0:3] + j spacing[1] axes[3:6] + k spacing[2] axes[6:9]."""
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("values", ctypes.POINTER(ctypes.c_float)),
        ("size", ctypes.c_uint32 * 3),
        ("spacing", ctypes.c_double * 3),
        ("origin", ctypes.c_double * 3),
        ("axes", ctypes.c_double * 9),
    ]


class DrrOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("values", ctypes.c_uint32),
        ("scale", ctypes.c_double),
        ("mu_water", ctypes.c_double),
        ("step", ctypes.c_double),
        ("i0", ctypes.c_double),
    ]


class DrrReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("covered", ctypes.c_size_t),
        ("max_line_integral", ctypes.c_double),
    ]


class CannyOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("sigma", ctypes.c_double),
        ("low", ctypes.c_double),
        ("high", ctypes.c_double),
        ("relative", ctypes.c_uint32),
        ("gap", ctypes.c_uint32),
    ]


lib.ssm_drr_options_default.restype = ssm_status
lib.ssm_drr_options_default.argtypes = [ctypes.POINTER(DrrOptions)]
lib.ssm_volume_drr.restype = ssm_status
lib.ssm_volume_drr.argtypes = [ctypes.c_void_p, ctypes.POINTER(Volume), ctypes.POINTER(Camera),
                               ctypes.POINTER(DrrOptions), _float_p, ctypes.c_size_t,
                               ctypes.POINTER(DrrReport)]
lib.ssm_canny_options_default.restype = ssm_status
lib.ssm_canny_options_default.argtypes = [ctypes.POINTER(CannyOptions)]
lib.ssm_canny_workspace_bytes.restype = ssm_status
lib.ssm_canny_workspace_bytes.argtypes = [ctypes.c_uint32, ctypes.c_uint32, _size_p]
lib.ssm_canny_edges.restype = ssm_status
lib.ssm_canny_edges.argtypes = [ctypes.c_void_p, _float_p, ctypes.c_uint32, ctypes.c_uint32,
                                ctypes.POINTER(CannyOptions), ctypes.c_void_p, ctypes.c_size_t,
                                ctypes.POINTER(ctypes.c_uint8), ctypes.c_size_t,
                                ctypes.POINTER(ctypes.c_uint8), ctypes.c_size_t, _size_p,
                                _size_p]


def drr_options_default(**fields):
    """DrrOptions with the library's defaults, then `fields` set (values=VOLUME_HOUNSFIELD...)."""
    options = DrrOptions()
    _check(lib.ssm_drr_options_default(ctypes.byref(options)))
    for name, value in fields.items():
        if not hasattr(options, name) or name == "struct_size":
            raise ValueError(f"drr_options_default: no field {name!r}")
        setattr(options, name, value)
    return options


def canny_options_default(**fields):
    """CannyOptions with the library's defaults, then `fields` set (sigma=..., gap=...)."""
    options = CannyOptions()
    _check(lib.ssm_canny_options_default(ctypes.byref(options)))
    for name, value in fields.items():
        if not hasattr(options, name) or name == "struct_size":
            raise ValueError(f"canny_options_default: no field {name!r}")
        setattr(options, name, value)
    return options


Drr = collections.namedtuple("Drr", "image report")
Drr.__doc__ = """volume_drr(): the (height, width) float32 image (L, or i0 exp(-L)) and its
DrrReport."""
CannyEdges = collections.namedtuple("CannyEdges", "edges region")
CannyEdges.__doc__ = """canny_edges(): (height, width) uint8 edge map (0/1) and the region its
closed edges enclose (0/1)."""


def volume_drr(context, values, camera, spacing=(1, 1, 1), origin=(0, 0, 0),
               axes=((1, 0, 0), (0, 1, 0), (0, 0, 1)), options=None):
    """The DRR of a volume seen by `camera` -> Drr. values: a (nz, ny, nx) array (x fastest, as
    numpy's C order of [z, y, x]); spacing, origin: 3 numbers each (x, y, z); axes: the unit
    directions of the x, y and z index axes. options: DrrOptions or None."""
    volume_values = _numbers("values", values)
    if volume_values.ndim != 3:
        raise ValueError(f"values: expected shape (nz, ny, nx), got "
                         f"{_shape_text(volume_values.shape)}")
    volume_values = np.ascontiguousarray(volume_values, dtype=np.float32)
    spacing = _doubles("spacing", spacing, (3,))
    origin = _doubles("origin", origin, (3,))
    axes = _doubles("axes", axes, (3, 3))
    volume = Volume(struct_size=ctypes.sizeof(Volume), values=c_pointer(volume_values))
    volume.size[:] = [volume_values.shape[2], volume_values.shape[1], volume_values.shape[0]]
    volume.spacing[:] = list(spacing)
    volume.origin[:] = list(origin)
    volume.axes[:] = list(axes.ravel())
    image = np.empty((camera.height, camera.width), np.float32)
    report = DrrReport(struct_size=ctypes.sizeof(DrrReport))
    _check(lib.ssm_volume_drr(context.handle, ctypes.byref(volume), ctypes.byref(camera),
                              ctypes.byref(options) if options is not None else None,
                              c_pointer(image), image.size, ctypes.byref(report)), context)
    return Drr(image, report)


def canny_edges(context, image, options=None):
    """Canny edges of a (height, width) image and the region they enclose -> CannyEdges.
    options: CannyOptions or None."""
    image = _numbers("image", image)
    if image.ndim != 2:
        raise ValueError(f"image: expected shape (height, width), got {_shape_text(image.shape)}")
    image = np.ascontiguousarray(image, dtype=np.float32)
    height, width = image.shape
    bytes_needed = ctypes.c_size_t(0)
    _check(lib.ssm_canny_workspace_bytes(width, height, ctypes.byref(bytes_needed)))
    workspace = np.empty(bytes_needed.value, np.uint8)
    edges = np.empty((height, width), np.uint8)
    region = np.empty((height, width), np.uint8)
    _check(lib.ssm_canny_edges(context.handle, c_pointer(image), width, height,
                               ctypes.byref(options) if options is not None else None,
                               workspace.ctypes.data_as(ctypes.c_void_p), workspace.size,
                               c_pointer(edges), edges.size, c_pointer(region), region.size,
                               None, None), context)
    return CannyEdges(edges, region)


# ---- the silhouette term's distances (ssm_distance_transform, ssm_contour_distance; eq. 7.2-7.3)
class ContourDistanceReport(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("d", ctypes.c_double),
        ("rms_px", ctypes.c_double),
        ("hausdorff_px", ctypes.c_double),
        ("contour_pixels_a", ctypes.c_size_t),
        ("contour_pixels_b", ctypes.c_size_t),
    ]


_uint8_p = ctypes.POINTER(ctypes.c_uint8)
lib.ssm_distance_transform_workspace_bytes.restype = ssm_status
lib.ssm_distance_transform_workspace_bytes.argtypes = [ctypes.c_uint32, ctypes.c_uint32, _size_p]
lib.ssm_distance_transform.restype = ssm_status
lib.ssm_distance_transform.argtypes = [ctypes.c_void_p, _uint8_p, ctypes.c_uint32,
                                       ctypes.c_uint32, ctypes.c_void_p, ctypes.c_size_t,
                                       _float_p, ctypes.c_size_t, _size_p]
lib.ssm_contour_distance.restype = ssm_status
lib.ssm_contour_distance.argtypes = [ctypes.c_void_p, _uint8_p, _uint8_p, ctypes.c_uint32,
                                     ctypes.c_uint32, ctypes.c_void_p, ctypes.c_size_t,
                                     _float_p, _float_p, ctypes.c_size_t,
                                     ctypes.POINTER(ContourDistanceReport)]

ContourDistance = collections.namedtuple("ContourDistance", "report distance_a distance_b")
ContourDistance.__doc__ = """contour_distance(): the ContourDistanceReport (d of eq. 7.3 in
pixels^2, rms_px, hausdorff_px, the contours' pixel counts) and the (height, width) float32
squared distance images to contour a and to contour b."""


def _image_mask(name, value):
    """A (height, width) image as contiguous uint8, nonzero = set."""
    array = _numbers(name, value) if not isinstance(value, np.ndarray) or value.dtype != bool \
        else value
    if array.ndim != 2:
        raise ValueError(f"{name}: expected shape (height, width), got "
                         f"{_shape_text(array.shape)}")
    if array.dtype != np.uint8:
        array = (array != 0).astype(np.uint8)
    return np.ascontiguousarray(array)


def _distance_workspace(width, height):
    bytes_needed = ctypes.c_size_t(0)
    _check(lib.ssm_distance_transform_workspace_bytes(width, height, ctypes.byref(bytes_needed)))
    return np.empty(bytes_needed.value, np.uint8)


def distance_transform(context, features):
    """The exact squared Euclidean distance (pixels^2) from every pixel of a (height, width)
    image to its nearest nonzero pixel -> (height, width) float32 (+inf without any)."""
    features = _image_mask("features", features)
    height, width = features.shape
    workspace = _distance_workspace(width, height)
    out = np.empty((height, width), np.float32)
    _check(lib.ssm_distance_transform(context.handle, c_pointer(features), width, height,
                                      workspace.ctypes.data_as(ctypes.c_void_p), workspace.size,
                                      c_pointer(out), out.size, None), context)
    return out


def contour_distance(context, mask_a, mask_b):
    """D of eq. 7.3 between two (height, width) silhouettes (nonzero = inside)
    -> ContourDistance."""
    mask_a = _image_mask("mask_a", mask_a)
    mask_b = _image_mask("mask_b", mask_b)
    if mask_a.shape != mask_b.shape:
        raise ValueError(f"mask_b: shape {_shape_text(mask_b.shape)} differs from mask_a's "
                         f"{_shape_text(mask_a.shape)}")
    height, width = mask_a.shape
    workspace = _distance_workspace(width, height)
    distance_a = np.empty((height, width), np.float32)
    distance_b = np.empty((height, width), np.float32)
    report = ContourDistanceReport(struct_size=ctypes.sizeof(ContourDistanceReport))
    _check(lib.ssm_contour_distance(context.handle, c_pointer(mask_a), c_pointer(mask_b), width,
                                    height, workspace.ctypes.data_as(ctypes.c_void_p),
                                    workspace.size, c_pointer(distance_a), c_pointer(distance_b),
                                    distance_a.size, ctypes.byref(report)), context)
    return ContourDistance(report, distance_a, distance_b)


# ---- statistical shape models (ssm_model_*; layout of .ssm files: docs/model-format.md) -----
MODEL_FORMAT_VERSION = 1
LANDMARK_VERTEX, LANDMARK_SURFACE_POINT = 0, 1
POSE_NONE, POSE_RIGID, POSE_SIMILARITY = 0, 1, 2


class ModelProperties(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("format_version", ctypes.c_uint32),
        ("point_count", ctypes.c_uint32),
        ("mode_count", ctypes.c_uint32),
        ("triangle_count", ctypes.c_uint32),
        ("landmark_count", ctypes.c_uint32),
        ("region_count", ctypes.c_uint32),
        ("metadata_count", ctypes.c_uint32),
        ("training_shape_count", ctypes.c_uint32),
        ("total_variance", ctypes.c_double),
        ("mean", ctypes.POINTER(ctypes.c_float)),
        ("modes", ctypes.POINTER(ctypes.c_float)),
        ("variances", ctypes.POINTER(ctypes.c_float)),
        ("triangles", ctypes.POINTER(ctypes.c_uint32)),
    ]


class Landmark(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("name", ctypes.c_char_p),
        ("kind", ctypes.c_int),
        ("element", ctypes.c_uint32),
        ("barycentric", ctypes.c_float * 3),
    ]


class Similarity(ctypes.Structure):
    """x -> scale * rotation * x + translation; rotation row-major, proper."""
    _fields_ = [
        ("scale", ctypes.c_double),
        ("rotation", ctypes.c_double * 9),
        ("translation", ctypes.c_double * 3),
    ]

    @classmethod
    def make(cls, scale=1.0, rotation=np.eye(3), translation=(0, 0, 0)):
        """rotation: a (3, 3) matrix or its 9 entries row by row; translation: 3 numbers."""
        rotation = _numbers("rotation", rotation).astype(np.float64)
        if rotation.shape not in ((3, 3), (9,)):
            raise ValueError(f"rotation: expected shape (3, 3) or (9,), "
                             f"got {_shape_text(rotation.shape)}")
        translation = _numbers("translation", translation).astype(np.float64)
        _check_shape("translation", translation, (3,))
        return cls(scale, (ctypes.c_double * 9)(*rotation.ravel()),
                   (ctypes.c_double * 3)(*translation))


class ProjectOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("noise_variance", ctypes.c_double),
        ("pose", ctypes.c_int),
        ("max_iterations", ctypes.c_uint32),
        ("tolerance", ctypes.c_double),
    ]


class Projection(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("transform", Similarity),
        ("rms_residual", ctypes.c_double),
        ("mahalanobis", ctypes.c_double),
        ("log_density", ctypes.c_double),
        ("iterations", ctypes.c_uint32),
        ("converged", ctypes.c_uint32),
    ]


lib.ssm_model_memory_required.restype = ssm_status
lib.ssm_model_memory_required.argtypes = [ctypes.c_void_p, ctypes.c_size_t,
                                          ctypes.POINTER(ctypes.c_size_t)]
lib.ssm_model_open.restype = ssm_status
lib.ssm_model_open.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                               ctypes.POINTER(ctypes.c_void_p)]
lib.ssm_model_close.restype = ssm_status
lib.ssm_model_close.argtypes = [ctypes.c_void_p]
lib.ssm_model_info.restype = ssm_status
lib.ssm_model_info.argtypes = [ctypes.c_void_p, ctypes.POINTER(ModelProperties)]
lib.ssm_model_metadata.restype = ssm_status
lib.ssm_model_metadata.argtypes = [ctypes.c_void_p, ctypes.c_uint32,
                                   ctypes.POINTER(ctypes.c_char_p),
                                   ctypes.POINTER(ctypes.c_char_p)]
lib.ssm_model_landmark.restype = ssm_status
lib.ssm_model_landmark.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(Landmark)]
lib.ssm_model_region.restype = ssm_status
lib.ssm_model_region.argtypes = [ctypes.c_void_p, ctypes.c_uint32,
                                 ctypes.POINTER(ctypes.c_char_p),
                                 ctypes.POINTER(ctypes.POINTER(ctypes.c_uint32)),
                                 ctypes.POINTER(ctypes.c_size_t)]
lib.ssm_model_find_landmark.restype = ssm_status
lib.ssm_model_find_landmark.argtypes = [ctypes.c_void_p, ctypes.c_char_p,
                                        ctypes.POINTER(ctypes.c_uint32)]
lib.ssm_model_find_region.restype = ssm_status
lib.ssm_model_find_region.argtypes = [ctypes.c_void_p, ctypes.c_char_p,
                                      ctypes.POINTER(ctypes.c_uint32)]
lib.ssm_model_landmark_position.restype = ssm_status
lib.ssm_model_landmark_position.argtypes = [ctypes.c_void_p, ctypes.c_uint32,
                                            ctypes.POINTER(ctypes.c_float), ctypes.c_size_t,
                                            ctypes.POINTER(ctypes.c_double * 3)]
lib.ssm_model_instance.restype = ssm_status
lib.ssm_model_instance.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_float),
                                   ctypes.c_size_t, ctypes.POINTER(Similarity),
                                   ctypes.POINTER(ctypes.c_float), ctypes.c_size_t]
lib.ssm_model_project_options_default.restype = ssm_status
lib.ssm_model_project_options_default.argtypes = [ctypes.POINTER(ProjectOptions)]
lib.ssm_model_project.restype = ssm_status
lib.ssm_model_project.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_float),
                                  ctypes.POINTER(ctypes.c_uint32), ctypes.c_size_t,
                                  ctypes.POINTER(ProjectOptions), ctypes.POINTER(ctypes.c_float),
                                  ctypes.c_size_t, ctypes.POINTER(Projection)]

# The child's sex for the WHO head-circumference band, and the bands (SSM_SEX_*, SSM_WHO_BAND_*).
SEX_UNKNOWN = 0
SEX_FEMALE = 1
SEX_MALE = 2
WHO_BAND_UNKNOWN = 0
WHO_BAND_BELOW_P3 = 1
WHO_BAND_P3_TO_P97 = 2
WHO_BAND_ABOVE_P97 = 3
WHO_BAND_NAMES = {WHO_BAND_UNKNOWN: "unknown", WHO_BAND_BELOW_P3: "below the 3rd centile",
                  WHO_BAND_P3_TO_P97: "3rd-97th centile",
                  WHO_BAND_ABOVE_P97: "above the 97th centile"}

MEASUREMENT_COUNT = 3  # porion width, nasion-occiput, vertex height
CONTACT_COUNT = 5      # porion_left, porion_right, nasion, occiput, vertex


class TemplateOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("soft_tissue_mm", ctypes.c_double * CONTACT_COUNT),
        ("measurement_sd_mm", ctypes.c_double),
        ("min_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("max_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("estimate_scale", ctypes.c_uint32),
        ("log_scale_sd", ctypes.c_double),
        ("max_iterations", ctypes.c_uint32),
        ("tolerance", ctypes.c_double),
        ("max_residual_mm", ctypes.c_double),
        ("max_mahalanobis", ctypes.c_double),
        # Appended: for the WHO band, both or neither (SEX_*; age -1 unknown, else 1..24).
        ("age_months", ctypes.c_int32),
        ("sex", ctypes.c_uint32),
    ]


class TemplateResult(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("skin_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("bone_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("fitted_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("residual_mm", ctypes.c_double * MEASUREMENT_COUNT),
        ("scale", ctypes.c_double),
        ("mahalanobis", ctypes.c_double),
        ("vertex_id", ctypes.c_uint32),
        ("iterations", ctypes.c_uint32),
        ("converged", ctypes.c_uint32),
        # Appended: the head indices of the template and its WHO 2006 band (ssm.h).
        ("head_circumference_bone_mm", ctypes.c_double),
        ("head_circumference_skin_mm", ctypes.c_double),
        ("cvai_percent", ctypes.c_double),
        ("max_width_mm", ctypes.c_double),
        ("max_length_mm", ctypes.c_double),
        ("indices_cephalic_index", ctypes.c_double),
        ("who_p3_mm", ctypes.c_double),
        ("who_p50_mm", ctypes.c_double),
        ("who_p97_mm", ctypes.c_double),
        ("indices_measured", ctypes.c_uint32),
        ("who_band", ctypes.c_int32),
        # Appended: the prior conditioned on the options' age and sex (age_prior_applied 1).
        ("prior_head_circumference_mm", ctypes.c_double),
        ("prior_head_circumference_sd_mm", ctypes.c_double),
        ("prior_cephalic_index", ctypes.c_double),
        ("prior_cephalic_index_sd", ctypes.c_double),
        ("prior_head_breadth_mm", ctypes.c_double),
        ("prior_head_breadth_sd_mm", ctypes.c_double),
        ("prior_head_length_mm", ctypes.c_double),
        ("prior_head_length_sd_mm", ctypes.c_double),
        ("prior_template_cephalic_index", ctypes.c_double),
        ("age_prior_applied", ctypes.c_uint32),
    ]


lib.ssm_template_options_default.restype = ssm_status
lib.ssm_template_options_default.argtypes = [ctypes.POINTER(TemplateOptions)]
lib.ssm_template_from_measurements.restype = ssm_status
lib.ssm_template_from_measurements.argtypes = [
    ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(TemplateOptions),
    ctypes.POINTER(ctypes.c_float), ctypes.c_size_t, ctypes.POINTER(ctypes.c_float),
    ctypes.c_size_t, ctypes.POINTER(ctypes.c_float), ctypes.c_size_t,
    ctypes.POINTER(TemplateResult)]


def template_options_default():
    options = TemplateOptions()
    _check(lib.ssm_template_options_default(ctypes.byref(options)))
    return options


# The measurement registry (include/ssm/ssm.h): every caliper and tape measurement a template
# can be made from, by stable id.
MEASUREMENT_SET_MAX = 16
INSTRUMENT_SPREADING_CALIPER = 0
INSTRUMENT_SLIDING_CALIPER = 1
INSTRUMENT_TAPE = 2


class MeasurementInfo(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("id", ctypes.c_int32),
        ("name", ctypes.c_char_p),
        ("abbreviation", ctypes.c_char_p),
        ("anatomical", ctypes.c_char_p),
        ("on_model", ctypes.c_char_p),
        ("instrument", ctypes.c_int),
        ("instrument_name", ctypes.c_char_p),
        ("skin_contacts", ctypes.c_uint32),
        ("soft_tissue_factor", ctypes.c_double),
        ("reading_sd_mm", ctypes.c_double),
        ("min_mm", ctypes.c_double),
        ("max_mm", ctypes.c_double),
        ("version", ctypes.c_uint32),
    ]


class MeasurementValue(ctypes.Structure):
    _fields_ = [
        ("id", ctypes.c_int32),
        ("value_mm", ctypes.c_double),
        ("sd_mm", ctypes.c_double),
    ]


class TemplateSetOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("soft_tissue_mm", ctypes.c_double),
        ("estimate_scale", ctypes.c_uint32),
        ("log_scale_sd", ctypes.c_double),
        ("max_iterations", ctypes.c_uint32),
        ("tolerance", ctypes.c_double),
        ("max_residual_mm", ctypes.c_double),
        ("max_mahalanobis", ctypes.c_double),
        ("head_frame", ctypes.c_uint32),
        ("age_months", ctypes.c_int32),
        ("sex", ctypes.c_uint32),
    ]


class TemplateSetResult(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("count", ctypes.c_uint32),
        ("id", ctypes.c_int32 * MEASUREMENT_SET_MAX),
        ("skin_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("bone_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("sd_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("fitted_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("residual_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("template_mm", ctypes.c_double * MEASUREMENT_SET_MAX),
        ("landmarks_mm", ctypes.c_double * 12),
        ("head_frame", ctypes.c_double * 12),
        ("cephalic_index", ctypes.c_double),
        ("scale", ctypes.c_double),
        ("mahalanobis", ctypes.c_double),
        ("iterations", ctypes.c_uint32),
        ("converged", ctypes.c_uint32),
        # Appended: the head indices of the template and its WHO 2006 band (ssm.h).
        ("head_circumference_bone_mm", ctypes.c_double),
        ("head_circumference_skin_mm", ctypes.c_double),
        ("cvai_percent", ctypes.c_double),
        ("max_width_mm", ctypes.c_double),
        ("max_length_mm", ctypes.c_double),
        ("indices_cephalic_index", ctypes.c_double),
        ("who_p3_mm", ctypes.c_double),
        ("who_p50_mm", ctypes.c_double),
        ("who_p97_mm", ctypes.c_double),
        ("indices_measured", ctypes.c_uint32),
        ("who_band", ctypes.c_int32),
        # Appended: the prior conditioned on the options' age and sex (age_prior_applied 1).
        ("prior_head_circumference_mm", ctypes.c_double),
        ("prior_head_circumference_sd_mm", ctypes.c_double),
        ("prior_cephalic_index", ctypes.c_double),
        ("prior_cephalic_index_sd", ctypes.c_double),
        ("prior_head_breadth_mm", ctypes.c_double),
        ("prior_head_breadth_sd_mm", ctypes.c_double),
        ("prior_head_length_mm", ctypes.c_double),
        ("prior_head_length_sd_mm", ctypes.c_double),
        ("prior_template_cephalic_index", ctypes.c_double),
        ("age_prior_applied", ctypes.c_uint32),
    ]


lib.ssm_measurement_count.restype = ssm_status
lib.ssm_measurement_count.argtypes = [ctypes.POINTER(ctypes.c_size_t)]
lib.ssm_measurement_describe.restype = ssm_status
lib.ssm_measurement_describe.argtypes = [ctypes.c_int32, ctypes.POINTER(MeasurementInfo)]
lib.ssm_measurement_find.restype = ssm_status
lib.ssm_measurement_find.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_int32)]
lib.ssm_template_set_options_default.restype = ssm_status
lib.ssm_template_set_options_default.argtypes = [ctypes.POINTER(TemplateSetOptions)]
lib.ssm_template_from_measurement_set.restype = ssm_status
lib.ssm_template_from_measurement_set.argtypes = [
    ctypes.c_void_p, ctypes.POINTER(MeasurementValue), ctypes.c_size_t,
    ctypes.POINTER(TemplateSetOptions), ctypes.POINTER(ctypes.c_float), ctypes.c_size_t,
    ctypes.POINTER(ctypes.c_float), ctypes.c_size_t, ctypes.POINTER(ctypes.c_float),
    ctypes.c_size_t, ctypes.POINTER(TemplateSetResult)]


def measurement_describe(id_):
    """The registry entry of measurement `id_` (a MeasurementInfo)."""
    info = MeasurementInfo(struct_size=ctypes.sizeof(MeasurementInfo))
    _check(lib.ssm_measurement_describe(id_, ctypes.byref(info)))
    return info


def measurements():
    """Every registry measurement, in id order (MeasurementInfo each)."""
    count = ctypes.c_size_t()
    _check(lib.ssm_measurement_count(ctypes.byref(count)))
    return [measurement_describe(i) for i in range(count.value)]


def measurement_find(name):
    """The id of the registry measurement called `name`."""
    out = ctypes.c_int32()
    _check(lib.ssm_measurement_find(name.encode(), ctypes.byref(out)))
    return out.value


def template_set_options_default():
    options = TemplateSetOptions()
    _check(lib.ssm_template_set_options_default(ctypes.byref(options)))
    return options


class ModelOpenOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("max_fit_points", ctypes.c_uint32),
        ("max_fit_triangles", ctypes.c_uint32),
    ]


FIT_DEFAULT_MAX_POINTS = 200000
FIT_DEFAULT_MAX_TRIANGLES = 400000


class FitOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("noise_sd_mm", ctypes.c_double),
        ("estimate_scale", ctypes.c_uint32),
        ("max_iterations", ctypes.c_uint32),
        ("tolerance", ctypes.c_double),
        ("coarse_points", ctypes.c_uint32),
        ("max_mahalanobis", ctypes.c_double),
        ("mahalanobis_policy", ctypes.c_uint32),
        ("skin", ctypes.c_uint32),
        ("soft_tissue_mm", ctypes.POINTER(ctypes.c_float)),
        ("soft_tissue_count", ctypes.c_size_t),
        ("align", ctypes.c_uint32),
        ("target_units_mm", ctypes.c_double),
        ("robust", ctypes.c_uint32),
        ("landmark_count", ctypes.c_uint32),
        ("landmarks", ctypes.c_double * 9),
        ("landmark_weight", ctypes.c_double),
    ]

    def set_landmarks(self, porion_left, porion_right, nasion):
        """Landmarks picked on the target (target units): the start of the fit and soft
        constraints (ssm.h, ssm_fit_options.landmarks)."""
        values = [float(c) for point in (porion_left, porion_right, nasion) for c in point]
        if len(values) != 9:
            raise ValueError("set_landmarks: each landmark needs 3 coordinates")
        for i, value in enumerate(values):
            self.landmarks[i] = value
        self.landmark_count = 3


class FitDistances(ctypes.Structure):
    _fields_ = [
        ("mean", ctypes.c_double),
        ("median", ctypes.c_double),
        ("rms", ctypes.c_double),
        ("max", ctypes.c_double),
        ("weight", ctypes.c_double),
        ("fraction_above", ctypes.c_double * 3),
        ("sample_count", ctypes.c_uint32),
    ]


class FitResult(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("transform", Similarity),
        ("energy", ctypes.c_double),
        ("mahalanobis", ctypes.c_double),
        ("iterations", ctypes.c_uint32),
        ("converged", ctypes.c_uint32),
        ("model_to_target", FitDistances),
        ("target_to_model", FitDistances),
        ("average_symmetric", ctypes.c_double),
        ("rms_symmetric", ctypes.c_double),
        ("max_symmetric", ctypes.c_double),
        ("noise_sd_mm", ctypes.c_double),
        ("max_mahalanobis", ctypes.c_double),
        ("verdict", ctypes.c_uint32),
        ("constrain_steps", ctypes.c_uint32),
        ("target_units_mm", ctypes.c_double),
        ("units_detected", ctypes.c_uint32),
        ("alignment_hypotheses", ctypes.c_uint32),
        ("alignment_chosen", ctypes.c_uint32),
        ("target_used", ctypes.c_uint32),
        ("target_outside_roi", ctypes.c_uint32),
        ("target_on_model_boundary", ctypes.c_uint32),
        ("target_beyond_bound", ctypes.c_uint32),
        ("target_normal_mismatch", ctypes.c_uint32),
        ("target_used_fraction", ctypes.c_double),
        ("model_used_fraction", ctypes.c_double),
        ("robust_bound_mm", ctypes.c_double),
        ("landmark_rms_mm", ctypes.c_double),
    ]


# ssm_fit_options.mahalanobis_policy and ssm_fit_result.verdict
FIT_REFUSE = 0
FIT_CONSTRAIN = 1
FIT_PLAUSIBLE = 0
FIT_CONSTRAINED = 1
FIT_IMPLAUSIBLE = 2


lib.ssm_model_open_options_default.restype = ssm_status
lib.ssm_model_open_options_default.argtypes = [ctypes.POINTER(ModelOpenOptions)]
lib.ssm_model_memory_required_with_options.restype = ssm_status
lib.ssm_model_memory_required_with_options.argtypes = [
    ctypes.c_void_p, ctypes.c_size_t, ctypes.POINTER(ModelOpenOptions),
    ctypes.POINTER(ctypes.c_size_t)]
lib.ssm_model_open_with_options.restype = ssm_status
lib.ssm_model_open_with_options.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                            ctypes.POINTER(ModelOpenOptions),
                                            ctypes.POINTER(ctypes.c_void_p)]
lib.ssm_fit_options_default.restype = ssm_status
lib.ssm_fit_options_default.argtypes = [ctypes.POINTER(FitOptions)]
lib.ssm_fit_surface.restype = ssm_status
lib.ssm_fit_surface.argtypes = [
    ctypes.c_void_p, ctypes.POINTER(ctypes.c_float), ctypes.c_size_t,
    ctypes.POINTER(ctypes.c_uint32), ctypes.c_size_t, ctypes.POINTER(ctypes.c_uint8),
    ctypes.c_size_t, ctypes.POINTER(FitOptions), ctypes.POINTER(ctypes.c_float), ctypes.c_size_t,
    ctypes.POINTER(ctypes.c_float), ctypes.c_size_t, ctypes.POINTER(FitResult)]


def model_open_options(max_fit_points=None, max_fit_triangles=None):
    """ModelOpenOptions with the defaults, overridden where given."""
    options = ModelOpenOptions()
    _check(lib.ssm_model_open_options_default(ctypes.byref(options)))
    if max_fit_points is not None:
        options.max_fit_points = max_fit_points
    if max_fit_triangles is not None:
        options.max_fit_triangles = max_fit_triangles
    return options


def fit_options_default():
    options = FitOptions()
    _check(lib.ssm_fit_options_default(ctypes.byref(options)))
    return options


def model_memory_required(data, max_fit_points=None, max_fit_triangles=None):
    """Arena bytes ssm_model_open needs for the .ssm bytes `data`: without surface-fit
    capacity unless max_fit_points / max_fit_triangles are given (then the library's defaults
    fill in the one not given)."""
    buffer = bytes(data)
    size = ctypes.c_size_t(0)
    if max_fit_points is None and max_fit_triangles is None:
        _check(lib.ssm_model_memory_required(buffer, len(buffer), ctypes.byref(size)))
        return size.value
    options = model_open_options(max_fit_points, max_fit_triangles)
    _check(lib.ssm_model_memory_required_with_options(buffer, len(buffer), ctypes.byref(options),
                                                      ctypes.byref(size)))
    return size.value


def model_project_options_default():
    options = ProjectOptions()
    _check(lib.ssm_model_project_options_default(ctypes.byref(options)))
    return options


Template = collections.namedtuple("Template", "weights vertices sd result")
Template.__doc__ = """Model.template_from_measurements(): (d,) float32 weights, (m, 3) float32
vertices (model frame, mm), (m,) float32 posterior SD per vertex (mm), the TemplateResult."""
SurfaceFit = collections.namedtuple("SurfaceFit", "weights vertices result")
SurfaceFit.__doc__ = """Model.fit_surface(): (d,) float32 weights, (m, 3) float32 vertices of the
fitted instance in the target's frame, the FitResult."""
Projected = collections.namedtuple("Projected", "weights projection")
Projected.__doc__ = """Model.project(): (d,) float32 weights and the Projection."""


# ---- shape from X-ray projections (ssm_xray_fit; docs/xray.md) -------------------------------
XRAY_SILHOUETTE, XRAY_THICKNESS, XRAY_EDGES = 0, 1, 2
XRAY_MAX_VIEWS, XRAY_MAX_LEVELS = 2, 8


class XrayTarget(ctypes.Structure):
    _fields_ = [
        ("pixels", ctypes.c_void_p),
        ("pixel_count", ctypes.c_size_t),
        ("kind", ctypes.c_uint32),
        ("edge_gap", ctypes.c_uint32),
    ]


class XrayFitOptions(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("modes", ctypes.c_uint32),
        ("levels", ctypes.c_uint32),
        ("max_iterations_per_level", ctypes.c_uint32),
        ("start_interval", ctypes.c_double),
        ("min_interval", ctypes.c_double),
        ("max_mahalanobis", ctypes.c_double),
        ("fit_pose", ctypes.c_uint32),
        ("pose_translation_mm", ctypes.c_double),
        ("pose_rotation_rad", ctypes.c_double),
        ("fit_intrinsics", ctypes.c_uint32),
        ("intrinsic_distance_mm", ctypes.c_double),
        ("intrinsic_principal_px", ctypes.c_double),
    ]


class XrayFitResult(ctypes.Structure):
    _fields_ = [
        ("struct_size", ctypes.c_size_t),
        ("transform", Similarity),
        ("pose", ctypes.c_double * 6),
        ("intrinsics", (ctypes.c_double * 3) * XRAY_MAX_VIEWS),
        ("cameras", Camera * XRAY_MAX_VIEWS),
        ("start_rms_px", ctypes.c_double),
        ("end_rms_px", ctypes.c_double),
        ("contour_distance_px2", ctypes.c_double),
        ("mahalanobis", ctypes.c_double),
        ("view_count", ctypes.c_uint32),
        ("evaluations", ctypes.c_uint32),
        ("iterations", ctypes.c_uint32),
        ("converged", ctypes.c_uint32),
    ]


lib.ssm_xray_fit_options_default.restype = ssm_status
lib.ssm_xray_fit_options_default.argtypes = [ctypes.POINTER(XrayFitOptions)]
lib.ssm_xray_fit_workspace_bytes.restype = ssm_status
lib.ssm_xray_fit_workspace_bytes.argtypes = [ctypes.c_void_p, ctypes.POINTER(Camera),
                                             ctypes.c_size_t, ctypes.POINTER(XrayFitOptions),
                                             _size_p]
lib.ssm_xray_fit.restype = ssm_status
lib.ssm_xray_fit.argtypes = [ctypes.c_void_p, ctypes.POINTER(Camera), ctypes.POINTER(XrayTarget),
                             ctypes.c_size_t, ctypes.POINTER(Similarity), _float_p,
                             ctypes.c_size_t, ctypes.POINTER(XrayFitOptions), ctypes.c_void_p,
                             ctypes.c_size_t, _float_p, ctypes.c_size_t, _float_p,
                             ctypes.c_size_t, ctypes.POINTER(XrayFitResult)]


def xray_fit_options_default(**fields):
    """XrayFitOptions with the library's defaults, then `fields` set (modes=3, fit_pose=1...)."""
    options = XrayFitOptions()
    _check(lib.ssm_xray_fit_options_default(ctypes.byref(options)))
    for name, value in fields.items():
        if not hasattr(options, name) or name == "struct_size":
            raise ValueError(f"xray_fit_options_default: no field {name!r}")
        setattr(options, name, value)
    return options


XrayFit = collections.namedtuple("XrayFit", "weights vertices result")
XrayFit.__doc__ = """Model.xray_fit(): (modes,) float32 weights, (m, 3) float32 vertices of the
fitted instance, the XrayFitResult (fitted T, intrinsics, cameras, contour distances)."""


def _xray_target(index, image, kind, edge_gap, camera):
    name = f"targets[{index}]"
    array = _numbers(name, image)
    _check_shape(name, array, (camera.height, camera.width))
    if kind == XRAY_THICKNESS:
        array = np.ascontiguousarray(array, dtype=np.float32)
    elif kind in (XRAY_SILHOUETTE, XRAY_EDGES):
        array = np.ascontiguousarray(array != 0, dtype=np.uint8)
    else:
        raise ValueError(f"{name}: kind {kind} is not XRAY_SILHOUETTE, XRAY_THICKNESS or "
                         "XRAY_EDGES")
    target = XrayTarget(array.ctypes.data_as(ctypes.c_void_p), array.size, kind, edge_gap)
    return target, array


class Model:
    """An .ssm model opened in `context` from `data` (bytes, or any buffer such as a numpy uint8
    array). The library reads the model's arrays in place until close(), and they must not
    change: the Model keeps its own copy, made once and 64-byte aligned (as mmap would be),
    which mean(), modes(), variances(), triangles() and regions() view without copying."""

    def __init__(self, context, data, max_fit_points=None, max_fit_triangles=None):
        """max_fit_points / max_fit_triangles: the largest fit_surface target (the memory for
        it is taken at open). Both None: no surface-fit capacity (ssm_model_open); one given:
        the library's default (FIT_DEFAULT_MAX_*) for the other."""
        self.context = context
        self.handle = None
        self._data = _aligned_copy(data)
        pointer = self._data.ctypes.data_as(ctypes.c_void_p)
        handle = ctypes.c_void_p()
        if max_fit_points is None and max_fit_triangles is None:
            _check(lib.ssm_model_open(context.handle, pointer, self._data.size,
                                      ctypes.byref(handle)), context)
        else:
            options = model_open_options(max_fit_points, max_fit_triangles)
            _check(lib.ssm_model_open_with_options(context.handle, pointer, self._data.size,
                                                   ctypes.byref(options), ctypes.byref(handle)),
                   context)
        self.handle = handle.value

    def info(self):
        info = ModelProperties(struct_size=ctypes.sizeof(ModelProperties))
        _check(lib.ssm_model_info(self.handle, ctypes.byref(info)), self.context)
        return info

    @property
    def point_count(self):
        return self.info().point_count

    @property
    def mode_count(self):
        return self.info().mode_count

    def _view(self, pointer, dtype, shape):
        """A read-only view of the model's bytes at `pointer` (one of the library's pointers
        into them) as an array of `shape`."""
        dtype = np.dtype(dtype)
        size = int(np.prod(shape)) * dtype.itemsize
        address = ctypes.cast(pointer, ctypes.c_void_p).value
        if size == 0:
            return np.empty(shape, dtype)
        offset = address - self._data.ctypes.data if address is not None else -1
        if offset < 0 or offset + size > self._data.size:
            raise SsmError(ERROR_INTERNAL, "a model array lies outside the model's bytes")
        return self._data[offset:offset + size].view(dtype).reshape(shape)

    def mean(self):
        """(m, 3) float32, a read-only view of the model's mean shape."""
        info = self.info()
        return self._view(info.mean, np.float32, (info.point_count, 3))

    def modes(self):
        """(d, m, 3) float32, a read-only view of the unit-length modes of variation."""
        info = self.info()
        return self._view(info.modes, np.float32, (info.mode_count, info.point_count, 3))

    def variances(self):
        """(d,) float32, a read-only view of the modes' variances (descending)."""
        info = self.info()
        return self._view(info.variances, np.float32, (info.mode_count,))

    def triangles(self):
        """(T, 3) uint32, a read-only view of the reference mesh's triangles (T = 0 for a point
        model)."""
        info = self.info()
        return self._view(info.triangles, np.uint32, (info.triangle_count, 3))

    def metadata(self):
        result = {}
        key, value = ctypes.c_char_p(), ctypes.c_char_p()
        for index in range(self.info().metadata_count):
            _check(lib.ssm_model_metadata(self.handle, index, ctypes.byref(key),
                                          ctypes.byref(value)), self.context)
            result[key.value.decode()] = value.value.decode()
        return result

    def landmarks(self):
        """[(name, kind, element, (w0, w1, w2))]"""
        result = []
        for index in range(self.info().landmark_count):
            landmark = Landmark(struct_size=ctypes.sizeof(Landmark))
            _check(lib.ssm_model_landmark(self.handle, index, ctypes.byref(landmark)),
                   self.context)
            result.append((landmark.name.decode(), landmark.kind, landmark.element,
                           tuple(landmark.barycentric)))
        return result

    def regions(self):
        """{name: (k,) uint32 vertex ids}, read-only views into the model's bytes."""
        result = {}
        name = ctypes.c_char_p()
        vertices = ctypes.POINTER(ctypes.c_uint32)()
        count = ctypes.c_size_t(0)
        for index in range(self.info().region_count):
            _check(lib.ssm_model_region(self.handle, index, ctypes.byref(name),
                                        ctypes.byref(vertices), ctypes.byref(count)),
                   self.context)
            result[name.value.decode()] = self._view(vertices, np.uint32, (count.value,))
        return result

    def find_landmark(self, name):
        """The index of the landmark called `name` (SsmError NOT_FOUND when there is none)."""
        index = ctypes.c_uint32(0)
        _check(lib.ssm_model_find_landmark(self.handle, name.encode(), ctypes.byref(index)),
               self.context)
        return index.value

    def find_region(self, name):
        """The index of the region called `name` (SsmError NOT_FOUND when there is none)."""
        index = ctypes.c_uint32(0)
        _check(lib.ssm_model_find_region(self.handle, name.encode(), ctypes.byref(index)),
               self.context)
        return index.value

    def landmark_position(self, landmark, vertices):
        """The exact point landmark `landmark` (an index or a name) defines on an instance
        (vertices: (m, 3), e.g. from instance(), template() or fit()), as 3 floats (double)."""
        index = self.find_landmark(landmark) if isinstance(landmark, str) else landmark
        vertices = _floats("vertices", vertices, ("m", 3))
        out = (ctypes.c_double * 3)()
        _check(lib.ssm_model_landmark_position(self.handle, index, c_pointer(vertices),
                                               vertices.size, ctypes.byref(out)), self.context)
        return np.array(out[:], dtype=np.float64)

    def instance(self, weights=(), transform=None):
        """T(mean + P b) as an (m, 3) float32 array. weights: k <= d shape weights b (1-D; the
        rest are 0), transform: a Similarity or None for the identity."""
        weights = _floats("weights", weights, ("k",))
        out = np.empty((self.point_count, 3), np.float32)
        _check(lib.ssm_model_instance(self.handle, c_pointer(weights) if weights.size else None,
                                      weights.size,
                                      ctypes.byref(transform) if transform else None,
                                      c_pointer(out), out.size), self.context)
        return out

    def project(self, points, ids=None, noise_variance=0.0, pose=POSE_NONE, max_iterations=None,
                tolerance=None):
        """-> Projected(weights, projection). points: (K, 3); ids: the K observed vertex ids,
        or None for a complete shape (K = m, in vertex order)."""
        options = model_project_options_default()
        options.noise_variance = noise_variance
        options.pose = pose
        if max_iterations is not None:
            options.max_iterations = max_iterations
        if tolerance is not None:
            options.tolerance = tolerance
        points = _floats("points", points, ("K", 3))
        # The C call reads point_count ids without their own count: the length is checked here.
        id_array = None if ids is None else _ids("ids", ids, (len(points),))
        weights = np.empty(self.mode_count, np.float32)
        projection = Projection(struct_size=ctypes.sizeof(Projection))
        _check(lib.ssm_model_project(self.handle, c_pointer(points), _optional_pointer(id_array),
                                     len(points), ctypes.byref(options), c_pointer(weights),
                                     weights.size, ctypes.byref(projection)), self.context)
        return Projected(weights, projection)

    def template_from_measurements(self, width_mm, length_mm, height_mm, options=None):
        """The cranial template for three caliper readings at the skin (mm): porion width,
        nasion-occiput, vertex height -> Template(weights, vertices, sd, result): vertices
        (m, 3) in the model frame (mm), sd one posterior SD per vertex (mm).
        options: a TemplateOptions (template_options_default()) or None."""
        measurements = (ctypes.c_double * MEASUREMENT_COUNT)(width_mm, length_mm, height_mm)
        info = self.info()
        weights = np.empty(info.mode_count, np.float32)
        vertices = np.empty((info.point_count, 3), np.float32)
        sd = np.empty(info.point_count, np.float32)
        result = TemplateResult(struct_size=ctypes.sizeof(TemplateResult))
        _check(lib.ssm_template_from_measurements(
            self.handle, measurements, ctypes.byref(options) if options is not None else None,
            c_pointer(weights), weights.size, c_pointer(vertices), vertices.size, c_pointer(sd),
            sd.size, ctypes.byref(result)), self.context)
        return Template(weights, vertices, sd, result)

    def template_from_measurement_set(self, readings, options=None):
        """The cranial template for two or more registry measurements at the skin.
        readings: {name or id: value_mm} or {name or id: (value_mm, sd_mm)} (sd 0 = the
        registry's reading SD) -> Template(weights, vertices, sd, result) with result a
        TemplateSetResult (landmarks, head frame, every registry measurement of the template).
        options: a TemplateSetOptions (template_set_options_default()) or None. With
        options.age_months and options.sex the prior is conditioned on them (the result's
        prior_* fields) and readings may be empty: the template of that age and sex's mean."""
        items = list(readings.items())
        values = (MeasurementValue * max(len(items), 1))()
        for i, (key, value) in enumerate(items):
            id_ = measurement_find(key) if isinstance(key, str) else int(key)
            value_mm, sd_mm = value if isinstance(value, (tuple, list)) else (value, 0.0)
            values[i] = MeasurementValue(id_, float(value_mm), float(sd_mm))
        info = self.info()
        weights = np.empty(info.mode_count, np.float32)
        vertices = np.empty((info.point_count, 3), np.float32)
        sd = np.empty(info.point_count, np.float32)
        result = TemplateSetResult(struct_size=ctypes.sizeof(TemplateSetResult))
        _check(lib.ssm_template_from_measurement_set(
            self.handle, values, len(items),
            ctypes.byref(options) if options is not None else None, c_pointer(weights),
            weights.size, c_pointer(vertices), vertices.size, c_pointer(sd), sd.size,
            ctypes.byref(result)), self.context)
        return Template(weights, vertices, sd, result)

    def fit_surface(self, points, triangles=None, roi=None, options=None):
        """Fits the model to a scan -> SurfaceFit(weights, vertices, result): vertices the
        fitted instance in the target's frame, (m, 3). points: (N, 3) in mm, cm or m (detected,
        or FitOptions.target_units_mm), in any pose; triangles: (T, 3)
        vertex ids, or None for a point cloud; roi: one flag per model vertex (nonzero = in the
        region of interest), or None for all. options: a FitOptions (fit_options_default())
        or None."""
        points = _floats("points", points, ("N", 3))
        triangle_array = None
        if triangles is not None:
            triangle_array = _ids("triangles", triangles, ("T", 3))
            if triangle_array.size == 0:
                triangle_array = None
        # roi_count goes to C, which checks it against m.
        roi_array = None if roi is None else _mask("roi", roi, ("m",))
        info = self.info()
        weights = np.empty(info.mode_count, np.float32)
        vertices = np.empty((info.point_count, 3), np.float32)
        result = FitResult(struct_size=ctypes.sizeof(FitResult))
        _check(lib.ssm_fit_surface(
            self.handle, c_pointer(points), len(points), _optional_pointer(triangle_array),
            0 if triangle_array is None else len(triangle_array), _optional_pointer(roi_array),
            0 if roi_array is None else roi_array.size,
            ctypes.byref(options) if options is not None else None, c_pointer(weights),
            weights.size, c_pointer(vertices), vertices.size, ctypes.byref(result)),
            self.context)
        return SurfaceFit(weights, vertices, result)

    def xray_fit(self, cameras, images, kinds=None, transform=None, start=None, options=None,
                 edge_gap=0):
        """Fits the model to one or two projections -> XrayFit. cameras: a Camera or a list of
        one or two; images: as many (height, width) arrays, of the kinds given (XRAY_SILHOUETTE
        by default; XRAY_THICKNESS float thickness, > 0 inside; XRAY_EDGES an edge map, its
        enclosed region with gaps up to 2 edge_gap closed). transform: a Similarity or None
        (identity); start: start weights or None (the mean); options: XrayFitOptions or None."""
        if isinstance(cameras, Camera):
            cameras = [cameras]
            images = [images]
        if len(cameras) != len(images):
            raise ValueError(f"xray_fit: {len(cameras)} cameras for {len(images)} images")
        if kinds is None:
            kinds = [XRAY_SILHOUETTE] * len(cameras)
        elif isinstance(kinds, int):
            kinds = [kinds] * len(cameras)
        camera_array = (Camera * len(cameras))(*cameras)
        targets, keep = [], []
        for index, (camera, image, kind) in enumerate(zip(cameras, images, kinds)):
            target, array = _xray_target(index, image, kind, edge_gap, camera)
            targets.append(target)
            keep.append(array)
        target_array = (XrayTarget * len(targets))(*targets)
        options = options if options is not None else xray_fit_options_default()
        start_array = None if start is None else _floats("start", start, ("k",))
        bytes_needed = ctypes.c_size_t(0)
        _check(lib.ssm_xray_fit_workspace_bytes(self.handle, camera_array, len(cameras),
                                                ctypes.byref(options), ctypes.byref(bytes_needed)),
               self.context)
        workspace = np.empty(bytes_needed.value, np.uint8)
        info = self.info()
        weights = np.empty(max(1, options.modes), np.float32)
        vertices = np.empty((info.point_count, 3), np.float32)
        result = XrayFitResult(struct_size=ctypes.sizeof(XrayFitResult))
        _check(lib.ssm_xray_fit(
            self.handle, camera_array, target_array, len(targets),
            ctypes.byref(transform) if transform is not None else None,
            _optional_pointer(start_array), 0 if start_array is None else start_array.size,
            ctypes.byref(options), workspace.ctypes.data_as(ctypes.c_void_p), workspace.size,
            c_pointer(weights), weights.size, c_pointer(vertices), vertices.size,
            ctypes.byref(result)), self.context)
        return XrayFit(weights[:options.modes], vertices, result)

    def close(self):
        if self.handle is not None:
            if self.context.handle is not None:
                _check(lib.ssm_model_close(self.handle))
            self.handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
