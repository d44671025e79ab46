"""ctypes bindings for libssm.so, the flat C API of ssmkit (include/ssm/ssm.h).

Every C function has a binding here with the same name (without the ssm_ prefix for the
Pythonic wrappers). Failures raise SsmError carrying the status and the library's message.

The library is found through $SSM_LIBRARY, else the path `cmake --install` wrote below (an
installed copy of this module), else build/lib/libssm.so next to this source tree, else the
system loader's search path (libssm.so.1).
"""
import ctypes
import os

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
    buffer = bytes(data)
    out = ctypes.c_uint32(0)
    _check(lib.ssm_crc32c(buffer, len(buffer), crc, ctypes.byref(out)))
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


def floats(values):
    """A ctypes float array from a flat sequence (e.g. [x0, y0, z0, x1, ...])."""
    return (ctypes.c_float * len(values))(*values)


def uint32s(values):
    return (ctypes.c_uint32 * len(values))(*values)


def scene_options_default():
    options = SceneOptions()
    _check(lib.ssm_scene_options_default(ctypes.byref(options)))
    return options


class Scene:
    """A query scene over a triangle mesh, owned by a Context (destroyed with it at the latest).

    vertices: flat [x, y, z, ...]; triangles: flat [i, j, k, ...]. Results are Python lists."""

    def __init__(self, context, vertices, triangles, options=None):
        self.context = context
        vertex_array = floats(vertices)
        triangle_array = uint32s(triangles)
        handle = ctypes.c_void_p()
        _check(lib.ssm_scene_create(context.handle, vertex_array, len(vertices) // 3,
                                    triangle_array, len(triangles) // 3,
                                    ctypes.byref(options) if options else None,
                                    ctypes.byref(handle)), context)
        self.handle = handle.value
        self.vertex_count = len(vertices) // 3

    def info(self):
        info = SceneInfo(struct_size=ctypes.sizeof(SceneInfo))
        _check(lib.ssm_scene_get_info(self.handle, ctypes.byref(info)), self.context)
        return info

    def closest_points(self, points, max_distance=float("inf"), signed=False):
        """Returns (points, triangles, barycentrics, distances) as flat lists."""
        n = len(points) // 3
        out_points, out_triangles = (ctypes.c_float * (3 * n))(), (ctypes.c_uint32 * n)()
        out_bary, out_distances = (ctypes.c_float * (3 * n))(), (ctypes.c_float * n)()
        _check(lib.ssm_scene_closest_points(self.handle, floats(points), n, max_distance,
                                            1 if signed else 0, out_points, out_triangles,
                                            out_bary, out_distances), self.context)
        return list(out_points), list(out_triangles), list(out_bary), list(out_distances)

    def first_hits(self, origins, directions, t_far=float("inf")):
        """Returns (t, triangles, barycentrics, points) as flat lists (t = inf on a miss)."""
        n = len(origins) // 3
        out_t, out_triangles = (ctypes.c_float * n)(), (ctypes.c_uint32 * n)()
        out_bary, out_points = (ctypes.c_float * (3 * n))(), (ctypes.c_float * (3 * n))()
        _check(lib.ssm_scene_first_hits(self.handle, floats(origins), floats(directions), n,
                                        t_far, out_t, out_triangles, out_bary, out_points),
               self.context)
        return list(out_t), list(out_triangles), list(out_bary), list(out_points)

    def thickness(self, origins, directions):
        """Returns (thickness, crossings, unresolved_count)."""
        n = len(origins) // 3
        out_thickness, out_crossings = (ctypes.c_float * n)(), (ctypes.c_uint32 * n)()
        unresolved = ctypes.c_size_t(0)
        _check(lib.ssm_scene_thickness(self.handle, floats(origins), floats(directions), n,
                                       out_thickness, out_crossings, ctypes.byref(unresolved)),
               self.context)
        return list(out_thickness), list(out_crossings), unresolved.value

    def all_hits(self, origin, direction, capacity=256):
        out_t, out_triangles = (ctypes.c_float * capacity)(), (ctypes.c_uint32 * capacity)()
        count = ctypes.c_size_t(0)
        _check(lib.ssm_scene_all_hits(self.handle, floats(origin), floats(direction), out_t,
                                      out_triangles, capacity, ctypes.byref(count)),
               self.context)
        return list(out_t[:count.value]), list(out_triangles[:count.value])

    def close(self):
        if self.handle is not None:
            if self.context.handle is not None:
                _check(lib.ssm_scene_destroy(self.handle))
            self.handle = None


def surface_distance(a, b, roi_a=None, roi_b=None):
    """Returns (report, per_vertex_a, per_vertex_b)."""
    report = SurfaceDistanceReport(struct_size=ctypes.sizeof(SurfaceDistanceReport))
    per_a, per_b = (ctypes.c_float * a.vertex_count)(), (ctypes.c_float * b.vertex_count)()
    mask = lambda roi: (ctypes.c_uint8 * len(roi))(*roi) if roi is not None else None
    _check(lib.ssm_surface_distance(a.handle, b.handle, mask(roi_a), mask(roi_b), per_a, per_b,
                                    ctypes.byref(report)), a.context)
    return report, list(per_a), list(per_b)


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
    def make(cls, scale=1.0, rotation=(1, 0, 0, 0, 1, 0, 0, 0, 1), translation=(0, 0, 0)):
        return cls(scale, (ctypes.c_double * 9)(*rotation), (ctypes.c_double * 3)(*translation))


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


def _float_array(values):
    values = list(values)
    return (ctypes.c_float * len(values))(*values)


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
    ]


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
    ]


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


class Model:
    """An .ssm model opened in `context` from `data` (bytes). The library reads the arrays in
    place, so the Model keeps its own copy of the bytes alive until close()."""

    def __init__(self, context, data, max_fit_points=None, max_fit_triangles=None):
        """max_fit_points / max_fit_triangles: the largest fit_surface target (the memory for
        it is taken at open). Both None: no surface-fit capacity (ssm_model_open); one given:
        the library's default (FIT_DEFAULT_MAX_*) for the other."""
        self.context = context
        data = bytes(data)
        # ctypes buffers come from malloc: aligned well beyond the 4 bytes the reader needs.
        self._data = (ctypes.c_char * len(data)).from_buffer_copy(data)
        handle = ctypes.c_void_p()
        if max_fit_points is None and max_fit_triangles is None:
            _check(lib.ssm_model_open(context.handle, self._data, len(data), ctypes.byref(handle)),
                   context)
        else:
            options = model_open_options(max_fit_points, max_fit_triangles)
            _check(lib.ssm_model_open_with_options(context.handle, self._data, len(data),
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

    def mean(self):
        info = self.info()
        return list(info.mean[:3 * info.point_count])

    def variances(self):
        info = self.info()
        return list(info.variances[:info.mode_count])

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
        """{name: [vertex ids]}"""
        result = {}
        name = ctypes.c_char_p()
        vertices = ctypes.POINTER(ctypes.c_uint32)()
        count = ctypes.c_size_t(0)
        for index in range(self.info().region_count):
            _check(lib.ssm_model_region(self.handle, index, ctypes.byref(name),
                                        ctypes.byref(vertices), ctypes.byref(count)),
                   self.context)
            result[name.value.decode()] = list(vertices[:count.value])
        return result

    def instance(self, weights=(), transform=None):
        """T(mean + P b) as a flat list of 3m floats."""
        out = (ctypes.c_float * (3 * self.point_count))()
        b = _float_array(weights) if len(weights) else None
        _check(lib.ssm_model_instance(self.handle, b, len(weights),
                                      ctypes.byref(transform) if transform else None, out,
                                      len(out)), self.context)
        return list(out)

    def project(self, points, ids=None, noise_variance=0.0, pose=POSE_NONE, max_iterations=None,
                tolerance=None):
        """Returns (weights, Projection). points: flat x y z list; ids: observed vertex ids, or
        None for a complete shape."""
        options = model_project_options_default()
        options.noise_variance = noise_variance
        options.pose = pose
        if max_iterations is not None:
            options.max_iterations = max_iterations
        if tolerance is not None:
            options.tolerance = tolerance
        count = len(points) // 3
        id_array = (ctypes.c_uint32 * len(ids))(*ids) if ids is not None else None
        weights = (ctypes.c_float * self.mode_count)()
        projection = Projection(struct_size=ctypes.sizeof(Projection))
        _check(lib.ssm_model_project(self.handle, _float_array(points), id_array, count,
                                     ctypes.byref(options), weights, len(weights),
                                     ctypes.byref(projection)), self.context)
        return list(weights), projection

    def template_from_measurements(self, width_mm, length_mm, height_mm, options=None):
        """The cranial template for three caliper readings at the skin (mm): porion width,
        nasion-occiput, vertex height. Returns (weights, vertices, sd, TemplateResult):
        vertices a flat x y z list (model frame, mm), sd one posterior SD per vertex (mm).
        options: a TemplateOptions (template_options_default()) or None."""
        measurements = (ctypes.c_double * MEASUREMENT_COUNT)(width_mm, length_mm, height_mm)
        weights = (ctypes.c_float * self.mode_count)()
        vertices = (ctypes.c_float * (3 * self.point_count))()
        sd = (ctypes.c_float * self.point_count)()
        result = TemplateResult(struct_size=ctypes.sizeof(TemplateResult))
        _check(lib.ssm_template_from_measurements(
            self.handle, measurements, ctypes.byref(options) if options is not None else None,
            weights, len(weights), vertices, len(vertices), sd, len(sd),
            ctypes.byref(result)), self.context)
        return list(weights), list(vertices), list(sd), result

    def fit_surface(self, points, triangles=None, roi=None, options=None):
        """Fits the model to a scan: points a flat x y z list (mm), triangles a flat list of
        vertex ids or None for a point cloud, roi one flag per model vertex or None for all.
        Returns (weights, vertices, FitResult): vertices the fitted instance in the target's
        frame as a flat x y z list. options: a FitOptions (fit_options_default()) or None."""
        count = len(points) // 3
        triangle_array = (ctypes.c_uint32 * len(triangles))(*triangles) if triangles else None
        roi_array = (ctypes.c_uint8 * len(roi))(*[1 if r else 0 for r in roi]) if roi else None
        weights = (ctypes.c_float * self.mode_count)()
        vertices = (ctypes.c_float * (3 * self.point_count))()
        result = FitResult(struct_size=ctypes.sizeof(FitResult))
        _check(lib.ssm_fit_surface(
            self.handle, _float_array(points), count, triangle_array,
            len(triangles) // 3 if triangles else 0, roi_array, len(roi) if roi else 0,
            ctypes.byref(options) if options is not None else None, weights, len(weights),
            vertices, len(vertices), ctypes.byref(result)), self.context)
        return list(weights), list(vertices), result

    def close(self):
        if self.handle is not None:
            if self.context.handle is not None:
                _check(lib.ssm_model_close(self.handle))
            self.handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
