/*
 * ssm.h - the flat C API of ssmkit, a statistical-shape-model kernel for surgical planning.
 *
 * This header is the specification. It compiles as C99 (-std=c99 -pedantic) and as C++.
 *
 * Conventions (apply to every function unless its comment says otherwise):
 *  - Every function returns ssm_status (0 = SSM_OK), except the few pure lookups that return a
 *    version number or a static string and cannot fail.
 *  - Handles are opaque and created/destroyed in pairs. All handles belong to an ssm_context.
 *    A handle is an encoded (slot, generation) value from a process-wide table, not a pointer
 *    (never dereference it): the library looks it up without reading the memory it seems to
 *    point to, so a handle that was closed or destroyed, whose context was destroyed (also when
 *    a new context is created in the same block), whose slot has been re-used, that is of
 *    another kind or that was made up is always refused with SSM_ERROR_INVALID_HANDLE and never
 *    acts on another object. At most 4096 contexts, models and scenes are live at once in a
 *    process; one more is refused with SSM_ERROR_OUT_OF_MEMORY ("the handle table is full").
 *  - Memory: the caller owns all memory. A context lives inside a block the caller provides; its
 *    size comes from ssm_context_memory_required(). The library never calls malloc after a
 *    create/open call returns; "May allocate: no" in a comment means no heap use at all.
 *  - Errors: on failure the context keeps a message naming what was wrong; ssm_last_error()
 *    returns it. Calls that fail before a context exists (NULL context, create failures), and
 *    calls refused for their handle (NULL_ARGUMENT for the handle, INVALID_HANDLE, BUSY), keep
 *    their message in thread-local storage, returned by ssm_last_error(NULL).
 *  - Thread-safety: functions that take a const context and pure lookups are thread-safe; a
 *    context must not be used by two threads at once unless a function says otherwise.
 *    Overlapping calls are detected and refused, never answered wrongly: a call that would use
 *    an object (or its context's arena or worker pool) while another thread's call does
 *    returns SSM_ERROR_BUSY and changes nothing. Calls that only read ("Thread-safe" below)
 *    may overlap; calls that use a model's or scene's workspace (projection, template, surface
 *    fit, scene queries) take the object alone; create/open/close/destroy and
 *    ssm_surface_distance take the whole context alone; ssm_fit_surface and the batch scene
 *    queries also take the context's worker pool. Retry or serialise on BUSY.
 *  - Options structs start with `size_t struct_size`; initialise them with their
 *    ssm_*_options_default() function, then change fields. Older callers that pass a smaller
 *    (older) struct_size keep working; new fields then take their defaults. A struct_size
 *    larger than this library's struct is refused (fields it does not know would be ignored).
 *  - Output structs (filled by the library) start with `size_t struct_size` too: set it to
 *    sizeof the struct. Any size from the struct's first published layout up is accepted: the
 *    library writes the fields both sides know, sets struct_size to the bytes it wrote, and
 *    leaves the rest of the caller's struct alone. A caller built against an older header keeps
 *    working when fields are appended; one built against a newer header sees from struct_size
 *    which fields this library filled. A size below the first layout is refused
 *    (SSM_ERROR_VERSION_MISMATCH) before anything is written. CHANGELOG.md lists every
 *    appended field with the version that added it.
 */
#ifndef SSM_SSM_H
#define SSM_SSM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(__GNUC__) && !defined(SSM_NO_VISIBILITY)
#define SSM_API __attribute__((visibility("default")))
#else
#define SSM_API
#endif

/* ---------------------------------------------------------------------------------------------
 * Version
 * ------------------------------------------------------------------------------------------- */

#define SSM_VERSION_MAJOR 0
#define SSM_VERSION_MINOR 1
#define SSM_VERSION_PATCH 0
/* Encoded as major * 10000 + minor * 100 + patch, as ssm_version() returns it. */
#define SSM_VERSION_NUMBER (SSM_VERSION_MAJOR * 10000 + SSM_VERSION_MINOR * 100 + SSM_VERSION_PATCH)
/* The ABI generation; it is the number in the SONAME (libssm.so.1). */
#define SSM_ABI_VERSION 1

/* The version of the library actually loaded (compare with SSM_VERSION_NUMBER).
 * Thread-safe. May allocate: no. */
SSM_API uint32_t ssm_version(void);

/* The same as "MAJOR.MINOR.PATCH". Static storage, never NULL. Thread-safe. May allocate: no. */
SSM_API const char* ssm_version_string(void);

/* ---------------------------------------------------------------------------------------------
 * Status codes. The numbering is stable: values are appended, never changed.
 * ------------------------------------------------------------------------------------------- */

typedef enum ssm_status {
  SSM_OK = 0,
  SSM_ERROR_NULL_ARGUMENT = 1,      /* a required pointer was NULL */
  SSM_ERROR_INVALID_ARGUMENT = 2,   /* a value is outside its documented range */
  SSM_ERROR_INVALID_HANDLE = 3,     /* a handle was destroyed or is of the wrong kind */
  SSM_ERROR_BUFFER_TOO_SMALL = 4,   /* a caller-provided block or array is too small */
  SSM_ERROR_OUT_OF_MEMORY = 5,      /* the memory block or the memory budget is exhausted */
  SSM_ERROR_NON_FINITE = 6,         /* NaN or infinity where a finite number is required */
  SSM_ERROR_IO = 7,                 /* a file could not be opened, read, written or renamed */
  SSM_ERROR_MALFORMED = 8,          /* input data violates its format */
  SSM_ERROR_UNSUPPORTED = 9,        /* a valid request this build cannot serve */
  SSM_ERROR_VERSION_MISMATCH = 10,  /* data or a struct from an incompatible version */
  SSM_ERROR_CHECKSUM = 11,          /* a payload checksum does not match */
  SSM_ERROR_NOT_CONVERGED = 12,     /* an iterative solver stopped before its tolerance */
  SSM_ERROR_IMPLAUSIBLE = 13,       /* well-formed input outside the plausible range */
  SSM_ERROR_DEVICE = 14,            /* a device reported an error */
  SSM_ERROR_DISCONNECTED = 15,      /* a device went away */
  SSM_ERROR_TIMEOUT = 16,           /* a device or operation did not answer in time */
  SSM_ERROR_NOT_FOUND = 17,         /* a named item does not exist */
  SSM_ERROR_INTERNAL = 18,          /* a broken invariant inside ssmkit: a bug, please report */
  SSM_ERROR_BUSY = 19,              /* the handle (or its context) is in use by another call */
  SSM_STATUS_COUNT = 20             /* number of codes above; not a status */
} ssm_status;

/* The enumerator's name, e.g. "SSM_ERROR_MALFORMED"; "SSM_STATUS_UNKNOWN" for values outside
 * [0, SSM_STATUS_COUNT). Static storage, never NULL. Thread-safe. May allocate: no. */
SSM_API const char* ssm_status_name(ssm_status status);

/* A one-line English description of the code (not of the particular failure: for that, see
 * ssm_last_error). Static storage, never NULL. Thread-safe. May allocate: no. */
SSM_API const char* ssm_status_str(ssm_status status);

/* ---------------------------------------------------------------------------------------------
 * Logging
 * ------------------------------------------------------------------------------------------- */

/* The largest |component| of a ray origin or direction, and of a scene vertex (see
 * ssm_scene_first_hits). */
#define SSM_MAX_RAY_COORDINATE 1e18f

typedef enum ssm_log_level {
  SSM_LOG_DEBUG = 0,
  SSM_LOG_INFO = 1,
  SSM_LOG_WARNING = 2,
  SSM_LOG_ERROR = 3,
  SSM_LOG_OFF = 4
} ssm_log_level;

/* Called synchronously from the thread that runs the library call. `message` is valid only
 * during the call (the callee copies what it keeps). Must not call back into the same context. */
typedef void (*ssm_log_fn)(void* user, ssm_log_level level, const char* message);

/* ---------------------------------------------------------------------------------------------
 * Context: the memory block, the error state and the log hook.
 * ------------------------------------------------------------------------------------------- */

typedef struct ssm_context ssm_context;

typedef struct ssm_context_options {
  size_t struct_size;        /* sizeof(ssm_context_options); set by the _default() function */
  size_t arena_bytes;        /* bytes reserved for models, scenes and solver workspaces that
                                are created in this context later (default 64 MiB) */
  ssm_log_fn log_callback;   /* NULL: no logging (default) */
  void* log_user;            /* passed to log_callback; owned by the caller */
  ssm_log_level log_level;   /* messages below this level are dropped (default WARNING) */
  uint32_t thread_count;     /* worker threads for batch calls and ssm_fit_surface, the
                                caller's included; 0 = all cores (default) */
} ssm_context_options;

/* Fills *options with the defaults and sets struct_size.
 * Errors: SSM_ERROR_NULL_ARGUMENT. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_context_options_default(ssm_context_options* options);

/* The number of bytes a memory block must have to hold a context created with `options`
 * (NULL = defaults). Includes the arena and alignment slack; any alignment of the block works.
 * Errors: SSM_ERROR_NULL_ARGUMENT (out_bytes), SSM_ERROR_INVALID_ARGUMENT / VERSION_MISMATCH
 * (options). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_context_memory_required(const ssm_context_options* options,
                                               size_t* out_bytes);

/* Creates a context inside the caller's block `memory` of `memory_size` bytes.
 * Ownership: the block stays the caller's; it must stay valid and unmoved until
 * ssm_context_destroy() returns, and is not freed by the library. *out_context is a handle
 * (see Conventions), not a pointer into the block.
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_BUFFER_TOO_SMALL (memory_size below
 * ssm_context_memory_required), SSM_ERROR_INVALID_ARGUMENT / VERSION_MISMATCH (options;
 * INVALID_ARGUMENT also for a block that holds a live context), SSM_ERROR_OUT_OF_MEMORY (the
 * handle table is full).
 * On failure *out_context is set to NULL and ssm_last_error(NULL) says why.
 * Thread-safe (for distinct blocks). May allocate: no. */
SSM_API ssm_status ssm_context_create(void* memory, size_t memory_size,
                                      const ssm_context_options* options,
                                      ssm_context** out_context);

/* Destroys a context and every handle created in it; afterwards the caller may reuse or free
 * the block. Destroying twice returns SSM_ERROR_INVALID_HANDLE, and so does every later use of
 * the context's handles, also after a new context was created in the same block.
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_INVALID_HANDLE, SSM_ERROR_BUSY (a call on the
 * context or one of its objects is running). May allocate: no. */
SSM_API ssm_status ssm_context_destroy(ssm_context* context);

/* The message of the last failed call on `context`, or, for context == NULL, of the last call
 * on this thread that failed without a usable context. "" when there was no error.
 * Never returns NULL. The string lives until the next call on the same context (or thread).
 * Thread-safe as the context is. May allocate: no. */
SSM_API const char* ssm_last_error(const ssm_context* context);

/* Clears the context's error message. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE.
 * May allocate: no. */
SSM_API ssm_status ssm_clear_error(ssm_context* context);

/* How much of the context's arena is in use. */
typedef struct ssm_memory_usage {
  size_t struct_size;      /* set by the caller to sizeof(ssm_memory_usage) */
  size_t block_bytes;      /* the caller's whole block */
  size_t arena_capacity;   /* bytes available to handles created in the context */
  size_t arena_used;       /* bytes in use now */
  size_t arena_high_water; /* the most ever in use */
} ssm_memory_usage;

/* Fills *out_usage (whose struct_size the caller sets). Errors: SSM_ERROR_NULL_ARGUMENT,
 * SSM_ERROR_INVALID_HANDLE, SSM_ERROR_INVALID_ARGUMENT (struct_size). Thread-safe with other
 * const calls. May allocate: no. */
SSM_API ssm_status ssm_context_memory_usage(const ssm_context* context,
                                            ssm_memory_usage* out_usage);

/* Replaces the log hook (callback may be NULL to silence). `user` is owned by the caller.
 * Errors: SSM_ERROR_NULL_ARGUMENT (context), SSM_ERROR_INVALID_HANDLE,
 * SSM_ERROR_INVALID_ARGUMENT (level). Not thread-safe. May allocate: no. */
SSM_API ssm_status ssm_context_set_log_callback(ssm_context* context, ssm_log_fn callback,
                                                void* user, ssm_log_level level);

/* Computes the CRC-32C (Castagnoli) of `size` bytes, continuing from `crc` (0 to start), as
 * used for model payloads and scanner frames; exposed so device software can check frames.
 * data may be NULL only when size == 0. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_crc32c(const void* data, size_t size, uint32_t crc, uint32_t* out_crc);

/* ---------------------------------------------------------------------------------------------
 * Query engine: closest points, rays, thickness, surface distances (Embree).
 *
 * A scene is a static BVH over one triangle mesh. Its mesh copy, normals and per-thread hit
 * buffers live in the context's arena; Embree's BVH lives on the heap (Embree has no allocator
 * hook) and is bounded by the scene's memory budget through Embree's memory monitor. The first
 * scene of a context starts its worker threads (context option thread_count).
 * Arena space of a destroyed scene is reused only when it was the most recently created
 * allocation in the arena (LIFO); otherwise it returns with the context.
 * After ssm_scene_create(), no query call allocates.
 * ------------------------------------------------------------------------------------------- */

typedef struct ssm_scene ssm_scene;

#define SSM_INVALID_ID 0xFFFFFFFFu

typedef enum ssm_build_quality {
  SSM_BUILD_QUALITY_LOW = 0,
  SSM_BUILD_QUALITY_MEDIUM = 1, /* default */
  SSM_BUILD_QUALITY_HIGH = 2    /* slower build (spatial splits), faster queries */
} ssm_build_quality;

typedef struct ssm_scene_options {
  size_t struct_size;               /* sizeof(ssm_scene_options); set by _default() */
  ssm_build_quality build_quality;  /* default MEDIUM */
  size_t memory_budget_bytes;       /* Embree heap this build may take; 0 = unlimited */
  uint32_t max_hits_per_ray;        /* capacity for all-hits/thickness per ray (default 256) */
  uint32_t reserved;                /* the first layout's padding: ignored */
  /* Added after the first layout (struct_size 32, which means 0 here). 1: precompute ring
   * certificates, so that batch closest-point queries near the surface are mostly answered
   * from one triangle's neighbourhood without a BVH traversal (same results, bit for bit).
   * Costs 128 bytes of arena per triangle and a slower build. Default 0. */
  uint32_t ring_certificates;
} ssm_scene_options;

/* Fills *options with defaults. Errors: SSM_ERROR_NULL_ARGUMENT. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_scene_options_default(ssm_scene_options* options);

typedef struct ssm_scene_memory {
  size_t struct_size;          /* set by the caller to sizeof(ssm_scene_memory) */
  size_t arena_bytes;          /* context arena the scene takes (exact upper bound) */
  size_t embree_steady_bytes;  /* estimated Embree heap after the build */
  size_t embree_peak_bytes;    /* estimated Embree heap peak during the build */
} ssm_scene_memory;

/* Estimates the memory a scene of this size needs in `context` (its thread count matters).
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH. May allocate: no. */
SSM_API ssm_status ssm_scene_memory_required(const ssm_context* context, uint32_t vertex_count,
                                             uint32_t triangle_count,
                                             const ssm_scene_options* options,
                                             ssm_scene_memory* out_memory);

/* Builds a scene over a mesh in caller arrays: `vertices` holds 3 floats (x, y, z) per vertex,
 * `triangles` 3 vertex indices per triangle (counter-clockwise seen from outside for signed
 * distances and thickness). The arrays are copied; the caller keeps ownership and may free them
 * on return. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_ARGUMENT (counts, index out of range,
 * build quality), NON_FINITE (a coordinate), OUT_OF_MEMORY (arena or memory budget), INTERNAL.
 * Not thread-safe for the same context. May allocate: yes (Embree's BVH, and the context's
 * worker threads on the first scene). */
SSM_API ssm_status ssm_scene_create(ssm_context* context, const float* vertices,
                                    uint32_t vertex_count, const uint32_t* triangles,
                                    uint32_t triangle_count, const ssm_scene_options* options,
                                    ssm_scene** out_scene);

/* Releases a scene (also done by ssm_context_destroy for scenes still alive).
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE (already destroyed). May allocate: no. */
SSM_API ssm_status ssm_scene_destroy(ssm_scene* scene);

typedef struct ssm_scene_info {
  size_t struct_size;           /* set by the caller to sizeof(ssm_scene_info) */
  uint32_t vertex_count;
  uint32_t triangle_count;
  int closed;                   /* 1: every edge has two consistently oriented triangles */
  uint32_t boundary_edge_count;
  double surface_area;
  size_t arena_bytes;           /* arena the scene holds */
  size_t embree_bytes;          /* Embree heap the scene holds (memory monitor) */
  size_t embree_peak_bytes;     /* Embree heap peak during its build (memory monitor) */
} ssm_scene_info;

/* Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH. Thread-safe. No alloc. */
SSM_API ssm_status ssm_scene_get_info(const ssm_scene* scene, ssm_scene_info* out_info);

/* Closest surface point to each of `count` points (3 floats each) within max_distance (pass
 * INFINITY for no limit). signed_distances != 0: negative inside, by angle-weighted
 * pseudonormals (needs a closed scene, else SSM_ERROR_UNSUPPORTED). Outputs may be NULL when
 * not wanted: out_points 3 floats per query, out_triangles (SSM_INVALID_ID when nothing is
 * within max_distance), out_barycentrics 3 floats per query (weights of the triangle's corners),
 * out_distances (+INFINITY when nothing within max_distance). Ties go to the lowest triangle id.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, NON_FINITE (a query point),
 * INVALID_ARGUMENT (max_distance NaN or negative), UNSUPPORTED. Runs on the context's worker
 * threads; not thread-safe for the same context. May allocate: no. */
SSM_API ssm_status ssm_scene_closest_points(ssm_scene* scene, const float* points, size_t count,
                                            float max_distance, int signed_distances,
                                            float* out_points, uint32_t* out_triangles,
                                            float* out_barycentrics, float* out_distances);

/* First hit of each ray (origins and directions: 3 floats each; directions non-zero, t in
 * units of |direction|) in (0, t_far]. On a miss: t = +INFINITY, triangle SSM_INVALID_ID,
 * barycentrics and points NaN. Outputs may be NULL.
 * Ray range (also for ssm_scene_thickness and ssm_scene_all_hits): every origin and direction
 * component must be finite (else NON_FINITE) and within +-1e18 (SSM_MAX_RAY_COORDINATE; Embree
 * cannot trace beyond its 1.844e18), else INVALID_ARGUMENT; the message names the ray's index
 * and component ("ray 3 origin z is 2e+18, outside +-1e+18"). Scene vertices have the same
 * bound (ssm_scene_create). Errors: as ssm_scene_closest_points, plus INVALID_ARGUMENT for a
 * zero or out-of-range direction or an out-of-range origin. May allocate: no. */
SSM_API ssm_status ssm_scene_first_hits(ssm_scene* scene, const float* origins,
                                        const float* directions, size_t count, float t_far,
                                        float* out_t, uint32_t* out_triangles,
                                        float* out_barycentrics, float* out_points);

/* Length inside the (closed) mesh along each ray from its origin to infinity (in mesh units;
 * directions need not be unit), the sum of entry-exit intervals, with crossings through shared edges and vertices counted once. A ray
 * whose crossings stay inconsistent after sideways retries of 1e-6 of the scene's diagonal
 * gets NaN and is counted in *out_unresolved (may be NULL); a ray with more crossings than
 * max_hits_per_ray gets NaN and makes the call return SSM_ERROR_BUFFER_TOO_SMALL after
 * finishing all rays. out_crossings may be NULL. Errors: as ssm_scene_first_hits,
 * UNSUPPORTED (scene not closed), BUFFER_TOO_SMALL. May allocate: no. */
SSM_API ssm_status ssm_scene_thickness(ssm_scene* scene, const float* origins,
                                       const float* directions, size_t count,
                                       float* out_thickness, uint32_t* out_crossings,
                                       size_t* out_unresolved);

/* Every crossing of one ray with the surface, sorted by t, duplicates at shared edges and
 * vertices removed: up to `capacity` entries into out_t / out_triangles (out_triangles may be
 * NULL); *out_count = the number stored. Errors: as ssm_scene_first_hits, BUFFER_TOO_SMALL
 * (more crossings than capacity or than max_hits_per_ray; the first ones are stored).
 * Uses the calling thread only. May allocate: no. */
SSM_API ssm_status ssm_scene_all_hits(ssm_scene* scene, const float origin[3],
                                      const float direction[3], float* out_t,
                                      uint32_t* out_triangles, size_t capacity,
                                      size_t* out_count);

/* One side of a surface distance: vertices of one mesh against the other's surface, each
 * vertex weighted by one third of the area of its triangles. Lengths in mesh units (mm). */
typedef struct ssm_distance_summary {
  double mean;                 /* area-weighted */
  double median;               /* area-weighted */
  double rms;                  /* area-weighted */
  double max;
  double area;                 /* total weight of the sampled vertices */
  double fraction_above_2mm;   /* area fraction farther than 2, 3, 4 mm (thesis Table 6.1) */
  double fraction_above_3mm;
  double fraction_above_4mm;
  uint32_t vertex_count;       /* sampled vertices */
} ssm_distance_summary;

typedef struct ssm_surface_distance_report {
  size_t struct_size;          /* set by the caller to sizeof(ssm_surface_distance_report) */
  ssm_distance_summary a_to_b;
  ssm_distance_summary b_to_a;
  double average_symmetric;    /* ASD (MICCAI 2007): area-weighted mean over both sides */
  double rms_symmetric;        /* RMSD */
  double max_symmetric;        /* MSD: the larger of both maxima (Hausdorff of the samples) */
  double squared_symmetric;    /* d2(A, B), thesis eq. 6.2 */
} ssm_surface_distance_report;

/* Surface distance between the meshes of scenes a and b (same context). roi_a / roi_b: optional
 * masks, one byte per vertex of a / b (nonzero = sampled); the other side's whole surface is
 * the target. out_per_vertex_a / _b: optional, one float per vertex, NaN outside the ROI.
 * Scratch of 8 bytes per vertex of the larger mesh comes from the context arena and is returned
 * before the call ends. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, INVALID_ARGUMENT
 * (different contexts, empty ROI), NON_FINITE (coordinates so large that vertex areas or
 * distances overflow; the message names mesh A or B), VERSION_MISMATCH, OUT_OF_MEMORY (arena
 * scratch). Not thread-safe for the same context. May allocate: no. */
SSM_API ssm_status ssm_surface_distance(const ssm_scene* a, const ssm_scene* b,
                                        const uint8_t* roi_a, const uint8_t* roi_b,
                                        float* out_per_vertex_a, float* out_per_vertex_b,
                                        ssm_surface_distance_report* out_report);

/* ---------------------------------------------------------------------------------------------
 * X-ray projections (Lamecker 2008, Ch. 7; docs/xray.md): a cone-beam camera (point source,
 * flat detector), its calibration from 3-D markers and their images, thickness and
 * silhouette images of a scene (over any mesh, e.g. a model instance from
 * ssm_model_instance()), DRRs of CT volumes and Canny edges; the fit of a model to
 * projections (ssm_xray_fit) follows the model section. Pixel (i, j) - column i, row j - has its centre at pixel coordinates
 * (i, j); its detector point is detector_origin + i * pixel_size[0] * axis_u
 * + j * pixel_size[1] * axis_v. Images are row major: pixel (i, j) at [j * width + i].
 * ------------------------------------------------------------------------------------------- */

typedef struct ssm_camera {
  size_t struct_size;          /* sizeof(ssm_camera); set by ssm_camera_default() */
  double source[3];            /* the X-ray source, in the scene's units (mm) */
  double detector_origin[3];   /* the centre of pixel (0, 0) */
  double axis_u[3];            /* unit: along a row (increasing column) */
  double axis_v[3];            /* unit, orthogonal to axis_u: down a column (increasing row) */
  double pixel_size[2];        /* detector length per pixel along axis_u, axis_v (> 0) */
  uint32_t width;              /* pixels along axis_u */
  uint32_t height;             /* pixels along axis_v */
} ssm_camera;

/* Fills *camera with the defaults and sets struct_size: source at the origin, detector origin at
 * the origin, axes x and y, 1 mm pixels, 0 x 0 pixels (not a usable camera until the geometry
 * and pixel count are set). Errors: SSM_ERROR_NULL_ARGUMENT. */
SSM_API ssm_status ssm_camera_default(ssm_camera* camera);

/* A camera given as input is read like an options struct (any struct_size from the first
 * layout up) and checked: finite values, unit axes orthogonal within 1e-9, positive pixel sizes
 * and counts, a source off the detector plane and within SSM_MAX_RAY_COORDINATE; a bad field is
 * SSM_ERROR_INVALID_ARGUMENT or NON_FINITE naming it. */

/* Projects `count` points (3 doubles each) to pixel coordinates (2 doubles each) where the ray
 * from the source through the point meets the detector. A point not in front of the source gets
 * NaN NaN and is counted in *out_behind (may be NULL). Errors: SSM_ERROR_NULL_ARGUMENT,
 * INVALID_HANDLE, VERSION_MISMATCH, INVALID_ARGUMENT / NON_FINITE (camera, named),
 * NON_FINITE (a point, by index). Thread-safe.
 * May allocate: no. */
SSM_API ssm_status ssm_camera_project(const ssm_context* context, const ssm_camera* camera,
                                      const double* points, size_t count, double* out_pixels,
                                      size_t* out_behind);

typedef struct ssm_calibration_options {
  size_t struct_size;          /* sizeof(ssm_calibration_options); set by _default() */
  uint32_t max_iterations;     /* refinement steps after the DLT (default 50, at most 10000) */
  double tolerance;            /* stop when a step changes the RMS error by less, relative
                                * (default 1e-12, >= 0) */
  double max_rms_pixels;       /* > 0: SSM_ERROR_NOT_CONVERGED when the final RMS reprojection
                                * error exceeds it (the report is written, the camera not);
                                * 0: no limit */
} ssm_calibration_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT. */
SSM_API ssm_status ssm_calibration_options_default(ssm_calibration_options* options);

typedef struct ssm_calibration_report {
  size_t struct_size;          /* set by the caller to sizeof(ssm_calibration_report) */
  double dlt_rms_pixels;       /* reprojection RMS of the DLT start */
  double rms_pixels;           /* after the refinement */
  double max_error_pixels;     /* largest single reprojection error after the refinement */
  double skew;                 /* the DLT's skew relative to its focal length (0 ideally) */
  uint32_t iterations;
} ssm_calibration_report;

/* Calibrates a camera from `count` markers: points (3 doubles each, scene units) and their
 * images (2 doubles each, pixel coordinates). `detector` gives the known pixel size and pixel
 * count (its geometry fields are ignored); the source, the detector origin and the axes are
 * recovered by a normalised DLT and a Levenberg-Marquardt refinement of the physical
 * parameters. *out_camera: struct_size set by the caller (an output struct); out_report may be
 * NULL. options NULL = defaults. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE,
 * VERSION_MISMATCH, NON_FINITE, INVALID_ARGUMENT (named: fewer than 6 markers, duplicate,
 * collinear or coplanar markers, markers that leave the DLT without a unique solution, markers
 * on both sides of the source, a bad pixel size or count, an option out of range),
 * NOT_CONVERGED (max_rms_pixels exceeded; only the report is written). Thread-safe.
 * May allocate: no. */
SSM_API ssm_status ssm_camera_calibrate(const ssm_context* context, const double* points,
                                        const double* pixels, size_t count,
                                        const ssm_camera* detector,
                                        const ssm_calibration_options* options,
                                        ssm_camera* out_camera,
                                        ssm_calibration_report* out_report);

typedef struct ssm_xray_image_report {
  size_t struct_size;          /* set by the caller to sizeof(ssm_xray_image_report) */
  size_t covered;              /* pixels with thickness > 0 (silhouette: pixels set to 1) */
  size_t unresolved;           /* thickness pixels whose crossings stayed inconsistent (NaN) */
  size_t overflowed;           /* thickness pixels with more crossings than max_hits_per_ray */
} ssm_xray_image_report;

/* The thickness image of a closed scene: per pixel the length inside the mesh along the ray
 * from the source to the pixel centre (the simulated X-ray path length, thesis Fig. 7.2), into
 * out_image (count >= width x height floats). Unresolvable pixels are NaN and counted in the
 * report; more crossings than the scene's max_hits_per_ray make the call return
 * SSM_ERROR_BUFFER_TOO_SMALL after the whole image is written. out_report may be NULL.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH, INVALID_ARGUMENT /
 * NON_FINITE (camera), UNSUPPORTED (scene not closed), BUFFER_TOO_SMALL (count, crossings).
 * Rows run on the context's worker threads; not thread-safe for the same context.
 * May allocate: no. */
SSM_API ssm_status ssm_scene_thickness_image(ssm_scene* scene, const ssm_camera* camera,
                                             float* out_image, size_t count,
                                             ssm_xray_image_report* out_report);

/* The silhouette of any scene (also an open surface such as a skull cap): out_mask[pixel] = 1
 * where the ray from the source through the pixel centre hits the mesh, else 0 (count >=
 * width x height bytes). out_report may be NULL (only `covered` is meaningful). Errors: as
 * ssm_scene_thickness_image except that open scenes are fine. May allocate: no. */
SSM_API ssm_status ssm_scene_silhouette_image(ssm_scene* scene, const ssm_camera* camera,
                                              uint8_t* out_mask, size_t count,
                                              ssm_xray_image_report* out_report);

/* A CT volume on the caller's grid (not copied): values[x + size[0] (y + size[1] z)], x fastest.
 * Voxel (i, j, k) sits at origin + i spacing[0] axes[0..2] + j spacing[1] axes[3..5]
 * + k spacing[2] axes[6..8] (axes: the unit directions of the index axes, spanning 3-D); the
 * value between voxel centres is the trilinear interpolant, 0 (air) outside them. */
typedef struct ssm_volume {
  size_t struct_size;          /* sizeof(ssm_volume) */
  const float* values;         /* size[0] * size[1] * size[2] finite values */
  uint32_t size[3];
  double spacing[3];           /* > 0, scene units (mm) */
  double origin[3];            /* the centre of voxel (0, 0, 0) */
  double axes[9];              /* row k: the unit direction of index axis k */
} ssm_volume;

/* ssm_drr_options.values */
#define SSM_VOLUME_ATTENUATION 0u /* mu = scale * value (1 / scene unit) */
#define SSM_VOLUME_HOUNSFIELD 1u  /* CT numbers: mu = mu_water (1 + HU / 1000), never below 0 */

typedef struct ssm_drr_options {
  size_t struct_size;          /* sizeof(ssm_drr_options); set by the _default() function */
  uint32_t values;             /* SSM_VOLUME_ATTENUATION (default) or SSM_VOLUME_HOUNSFIELD */
  double scale;                /* ATTENUATION: mu per unit of the values (default 1) */
  double mu_water;             /* HOUNSFIELD: water's mu, 1 / mm (default 0.02, about 70 keV) */
  double step;                 /* longest marching step; 0: half the finest spacing (default) */
  double i0;                   /* > 0: the image is Beer-Lambert's i0 exp(-L); 0: the line
                                  integrals L themselves (default 0) */
} ssm_drr_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT. */
SSM_API ssm_status ssm_drr_options_default(ssm_drr_options* options);

typedef struct ssm_drr_report {
  size_t struct_size;          /* set by the caller to sizeof(ssm_drr_report) */
  size_t covered;              /* pixels with L > 0 */
  double max_line_integral;    /* the largest L */
} ssm_drr_report;

/* The digitally reconstructed radiograph of a volume (thesis Sec. 7.4; docs/xray.md): per
 * pixel the line integral L of the attenuation along the ray from the source to the pixel
 * centre, by ray marching through the trilinear interpolant (each ray clipped to the grid's
 * box, midpoint steps of at most options->step), written as L or as i0 exp(-L) into out_image
 * (count >= width x height floats). options NULL = defaults; out_report may be NULL.
 * volume->struct_size must be sizeof(ssm_volume) (VERSION_MISMATCH otherwise).
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH, INVALID_ARGUMENT /
 * NON_FINITE (named: camera, an empty volume, spacings, axes that do not span 3-D, the step,
 * scale, mu_water, i0 or values out of range), BUFFER_TOO_SMALL (count). Runs on the calling
 * thread. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_volume_drr(const ssm_context* context, const ssm_volume* volume,
                                  const ssm_camera* camera, const ssm_drr_options* options,
                                  float* out_image, size_t count, ssm_drr_report* out_report);

typedef struct ssm_canny_options {
  size_t struct_size;          /* sizeof(ssm_canny_options); set by the _default() function */
  double sigma;                /* Gaussian SD in pixels (default 1; 0: no smoothing; <= 10) */
  double low;                  /* hysteresis thresholds on the gradient magnitude, 0 <= low <= */
  double high;                 /* high; fractions of the largest gradient (default 0.1, 0.25) */
  uint32_t relative;           /* 1: low and high are fractions (default); 0: absolute values */
  uint32_t gap;                /* the enclosed region closes outline gaps up to 2 gap pixels
                                  (default 0) */
} ssm_canny_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT. */
SSM_API ssm_status ssm_canny_options_default(ssm_canny_options* options);

/* The scratch bytes ssm_canny_edges() needs for a width x height image (16 per pixel and
 * alignment slack). Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_ARGUMENT (an empty image).
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_canny_workspace_bytes(uint32_t width, uint32_t height, size_t* out_bytes);

/* Canny edges of an X-ray image (width x height finite floats, row major; docs/xray.md):
 * Gaussian, Sobel gradient, non-maximum suppression on 4 directions, hysteresis. out_edges
 * (edge_count >= width x height bytes) gets 1 on the edges, else 0; out_region (may be NULL,
 * region_count >= width x height) the silhouette they enclose: the pixels not reached from
 * the border through 4-connected non-edge pixels, without the outline, gaps up to 2 gap pixels
 * closed (SSM_XRAY_EDGES of ssm_xray_fit takes the edge map and does the same). workspace:
 * ssm_canny_workspace_bytes() bytes of the caller's. *out_edge_count, *out_region_count may be
 * NULL. options NULL = defaults. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE,
 * VERSION_MISMATCH, INVALID_ARGUMENT (named: thresholds out of order, sigma, relative),
 * NON_FINITE (a pixel), BUFFER_TOO_SMALL (workspace or outputs). Thread-safe (distinct
 * workspaces). May allocate: no. */
SSM_API ssm_status ssm_canny_edges(const ssm_context* context, const float* image, uint32_t width,
                                   uint32_t height, const ssm_canny_options* options,
                                   void* workspace, size_t workspace_bytes, uint8_t* out_edges,
                                   size_t edge_count, uint8_t* out_region, size_t region_count,
                                   size_t* out_edge_count, size_t* out_region_count);

/* The silhouette term's distances (thesis Sec. 7.3, eq. 7.2-7.3; docs/xray.md): the exact
 * Euclidean distance transform (Felzenszwalb & Huttenlocher's lower envelope of parabolas) and
 * the contour distance D that ssm_xray_fit minimises, on the caller's images (row major,
 * width x height; distances in pixels: times the pixel size for lengths). */

/* The workspace bytes ssm_distance_transform() and ssm_contour_distance() need for a
 * width x height image (the largest of the two; about 10 bytes per pixel and alignment slack).
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_ARGUMENT (an empty image, or one above 2896 pixels a
 * side, where squared distances stop being exact in float). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_distance_transform_workspace_bytes(uint32_t width, uint32_t height,
                                                          size_t* out_bytes);

/* out_squared_distance[p] = the squared Euclidean distance (pixels^2) from pixel p to the
 * nearest pixel with features[] != 0 (0 on the features; exact: integers), +infinity everywhere
 * when there is no feature pixel; count >= width x height floats. *out_feature_count (may be
 * NULL): the feature pixels. workspace: ssm_distance_transform_workspace_bytes() bytes of the
 * caller's (any alignment). Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH,
 * INVALID_ARGUMENT (the image size), BUFFER_TOO_SMALL (workspace, count). Thread-safe (distinct
 * workspaces). May allocate: no. */
SSM_API ssm_status ssm_distance_transform(const ssm_context* context, const uint8_t* features,
                                          uint32_t width, uint32_t height, void* workspace,
                                          size_t workspace_bytes, float* out_squared_distance,
                                          size_t count, size_t* out_feature_count);

typedef struct ssm_contour_distance_report {
  size_t struct_size;          /* set by the caller to sizeof(ssm_contour_distance_report) */
  double d;                    /* eq. 7.3: sum over s of d(x, s')^2 + sum over s' of d(x', s)^2
                                  (pixels^2); 0 when both contours are empty, +inf when one is */
  double rms_px;               /* sqrt(d / (|s| + |s'|)): the RMS contour distance */
  double hausdorff_px;         /* the largest d(x, .) over both contours */
  size_t contour_pixels_a;     /* |s|: mask_a's pixels with a 4-neighbour outside it (pixels */
  size_t contour_pixels_b;     /* |s'|   beyond the image border count as outside) */
} ssm_contour_distance_report;

/* The contour distance D of eq. 7.3 between two silhouettes (masks, nonzero = inside, width x
 * height each), as ssm_xray_fit scores a view: the contours s, s' of the masks and the squared
 * distance images to each (eq. 7.2), D summing each contour's pixels in the other's image.
 * out_distance_a / out_distance_b (may be NULL; count >= width x height floats each): those
 * distance images, the squared distance to contour a / b (+inf when that contour is empty).
 * workspace: ssm_distance_transform_workspace_bytes() bytes of the caller's.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH (out_report's
 * struct_size), INVALID_ARGUMENT (the image size), BUFFER_TOO_SMALL (workspace, count).
 * Thread-safe (distinct workspaces). May allocate: no. */
SSM_API ssm_status ssm_contour_distance(const ssm_context* context, const uint8_t* mask_a,
                                        const uint8_t* mask_b, uint32_t width, uint32_t height,
                                        void* workspace, size_t workspace_bytes,
                                        float* out_distance_a, float* out_distance_b,
                                        size_t count, ssm_contour_distance_report* out_report);

/* ---------------------------------------------------------------------------------------------
 * Statistical shape models: .ssm files (layout: docs/model-format.md), instances
 * S(b, T) = T(mean + P b) (thesis eq. 4.10) and projection of shapes onto the model (eq. 4.11).
 * A model is opened in place from the caller's bytes; only its handle and a fixed projection
 * workspace come from the context's arena. Points are float triples x0 y0 z0 x1 y1 z1 ...
 * ------------------------------------------------------------------------------------------- */

/* The .ssm format version this library reads. */
#define SSM_MODEL_FORMAT_VERSION 1

typedef struct ssm_model ssm_model;

/* Target capacity of ssm_fit_surface(), fixed when a model is opened (the memory for the
 * largest target is taken then): ssm_model_open_with_options() with NULL or default options
 * reserves these (about 25 MB of arena for the target side, on top of the model's part:
 * ssm_model_memory_required_with_options() says how much). The plain ssm_model_open() and
 * ssm_model_memory_required() reserve no fit capacity (max_fit_points 0), so arenas sized
 * before surface fitting existed still fit; ssm_fit_surface() on such a model returns
 * SSM_ERROR_UNSUPPORTED. */
#define SSM_FIT_DEFAULT_MAX_POINTS 200000u
#define SSM_FIT_DEFAULT_MAX_TRIANGLES 400000u

typedef struct ssm_model_open_options {
  size_t struct_size;          /* sizeof(ssm_model_open_options); set by the _default() function */
  uint32_t max_fit_points;     /* largest ssm_fit_surface target (points or mesh vertices);
                                  default SSM_FIT_DEFAULT_MAX_POINTS; 0: no surface fitting */
  uint32_t max_fit_triangles;  /* largest mesh target; default SSM_FIT_DEFAULT_MAX_TRIANGLES */
} ssm_model_open_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_open_options_default(ssm_model_open_options* options);

/* The arena bytes ssm_model_open() takes from a context for the model in `data` (its handle,
 * projection and template workspaces; no surface-fit capacity; the model data itself is not
 * copied). Validates `data` exactly as ssm_model_open does. Errors: as
 * ssm_model_open (recorded for ssm_last_error(NULL)). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_memory_required(const void* data, size_t size, size_t* out_bytes);

/* As ssm_model_memory_required() for ssm_model_open_with_options() with `options` (NULL =
 * defaults). Extra errors: SSM_ERROR_VERSION_MISMATCH (struct_size). */
SSM_API ssm_status ssm_model_memory_required_with_options(const void* data, size_t size,
                                                          const ssm_model_open_options* options,
                                                          size_t* out_bytes);

/* Opens the .ssm model held in `data` (`size` bytes, e.g. an mmap of the file), without copying
 * it: the model's arrays are read in place. Checks the header and payload checksums and every
 * count, offset and id before accepting the model, and its contents as every ssmkit command
 * does (one validation, docs/model-format.md): orthonormal modes, total_variance at least the
 * sum of the variances, a training-shape count <= 2^24, distinct triangle corners, vertex
 * landmarks with weights (1, 0, 0), unique landmark, region and metadata names.
 * Ownership: `data` stays the caller's; it must be 4-byte aligned (64-byte alignment, as mmap
 * gives, aligns the arrays for SIMD) and must stay valid and unchanged until ssm_model_close().
 * *out_model lives in the context's arena and is valid until ssm_model_close() or
 * ssm_context_destroy().
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_INVALID_HANDLE (context), SSM_ERROR_MALFORMED
 * (not a model, truncated, absurd counts, bad offsets or ids), SSM_ERROR_CHECKSUM (corrupted),
 * SSM_ERROR_VERSION_MISMATCH, SSM_ERROR_NON_FINITE (NaN in the arrays), SSM_ERROR_INVALID_ARGUMENT
 * (misaligned data), SSM_ERROR_OUT_OF_MEMORY (arena too small: see ssm_model_memory_required),
 * SSM_ERROR_UNSUPPORTED (big-endian host). On failure *out_model is NULL.
 * Not thread-safe for the same context. May allocate: no (takes arena memory). */
SSM_API ssm_status ssm_model_open(ssm_context* context, const void* data, size_t size,
                                  ssm_model** out_model);

/* As ssm_model_open() with the surface-fit capacity of `options` (NULL = defaults). Extra
 * errors: SSM_ERROR_VERSION_MISMATCH (struct_size), SSM_ERROR_INTERNAL (the worker threads
 * could not be started). May allocate: yes, once per context: the first model opened with
 * fit capacity starts the context's ssm_fit_surface worker threads (thread_count != 1); they
 * stop in ssm_context_destroy. */
SSM_API ssm_status ssm_model_open_with_options(ssm_context* context, const void* data, size_t size,
                                               const ssm_model_open_options* options,
                                               ssm_model** out_model);

/* Closes a model; afterwards the caller may release its data. The arena is a bump allocator:
 * the model's arena memory is reused at once only if nothing was taken from the arena after
 * it, otherwise when the context is destroyed. Closing twice returns SSM_ERROR_INVALID_HANDLE.
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_INVALID_HANDLE. Not thread-safe for the same
 * model or context. May allocate: no. */
SSM_API ssm_status ssm_model_close(ssm_model* model);

/* What ssm_model_info() reports. The pointers point into the caller's model data (no copies)
 * and are valid while it is. */
typedef struct ssm_model_properties {
  size_t struct_size;            /* set by the caller to sizeof(ssm_model_properties) */
  uint32_t format_version;       /* SSM_MODEL_FORMAT_VERSION */
  uint32_t point_count;          /* m: vertices of the reference mesh */
  uint32_t mode_count;           /* d: modes of variation */
  uint32_t triangle_count;       /* triangles of the reference mesh (0 for point models) */
  uint32_t landmark_count;
  uint32_t region_count;
  uint32_t metadata_count;
  uint32_t training_shape_count; /* shapes the model was built from; 0 = unknown */
  double total_variance;         /* variance of the training data over all modes, kept or not */
  const float* mean;             /* 3m floats */
  const float* modes;            /* d * 3m floats; mode k (unit length) at modes + k * 3m */
  const float* variances;        /* d floats, descending, > 0 */
  const uint32_t* triangles;     /* 3 * triangle_count vertex ids */
} ssm_model_properties;

/* Fills *out_info (whose struct_size the caller sets). Errors: SSM_ERROR_NULL_ARGUMENT,
 * SSM_ERROR_INVALID_HANDLE, SSM_ERROR_VERSION_MISMATCH (struct_size). Thread-safe.
 * May allocate: no. */
SSM_API ssm_status ssm_model_info(const ssm_model* model, ssm_model_properties* out_info);

/* Metadata entry `index` (< metadata_count): provenance such as "builder", "inputs" (one per
 * line), "date" (ISO 8601 UTC), "tool_version". *out_key and *out_value are NUL-terminated
 * UTF-8 strings inside the model data. Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE,
 * SSM_ERROR_NOT_FOUND (index out of range). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_metadata(const ssm_model* model, uint32_t index,
                                      const char** out_key, const char** out_value);

typedef enum ssm_landmark_kind {
  SSM_LANDMARK_VERTEX = 0,       /* a vertex of the reference mesh */
  SSM_LANDMARK_SURFACE_POINT = 1 /* a point on a triangle, by barycentric weights */
} ssm_landmark_kind;

typedef struct ssm_landmark {
  size_t struct_size;      /* set by the caller to sizeof(ssm_landmark) */
  const char* name;        /* NUL-terminated, inside the model data */
  ssm_landmark_kind kind;
  uint32_t element;        /* vertex id (VERTEX) or triangle id (SURFACE_POINT) */
  float barycentric[3];    /* weights of the triangle's vertices; (1, 0, 0) for VERTEX */
} ssm_landmark;

/* Named landmark `index` (< landmark_count). Its position on an instance is
 * sum_c barycentric[c] * point[triangle vertex c] (or the vertex itself).
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH (struct_size), NOT_FOUND.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_landmark(const ssm_model* model, uint32_t index,
                                      ssm_landmark* out_landmark);

/* Named vertex region `index` (< region_count): *out_name (NUL-terminated) and *out_count
 * vertex ids at *out_vertices, all inside the model data. Errors: SSM_ERROR_NULL_ARGUMENT,
 * INVALID_HANDLE, NOT_FOUND. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_region(const ssm_model* model, uint32_t index, const char** out_name,
                                    const uint32_t** out_vertices, size_t* out_count);

/* The index of the landmark or region called `name` (NUL-terminated; names are unique in a
 * model). Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, SSM_ERROR_NOT_FOUND (the message
 * names the name). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_find_landmark(const ssm_model* model, const char* name,
                                           uint32_t* out_index);
SSM_API ssm_status ssm_model_find_region(const ssm_model* model, const char* name,
                                         uint32_t* out_index);

/* The position of landmark `index` on an instance of the model (`vertices`: 3 floats per
 * point, vertex_float_count >= 3 * point_count, e.g. the output of ssm_model_instance(),
 * ssm_template_from_measurements() or ssm_fit_surface()): the exact point the landmark
 * defines, sum_c barycentric[c] * vertex[c], in the instance's frame, in double precision.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, NOT_FOUND (index), BUFFER_TOO_SMALL,
 * SSM_ERROR_NON_FINITE (a vertex the landmark uses is not finite). Thread-safe. May allocate:
 * no. */
SSM_API ssm_status ssm_model_landmark_position(const ssm_model* model, uint32_t index,
                                               const float* vertices, size_t vertex_float_count,
                                               double out_position[3]);

/* x -> scale * rotation * x + translation. rotation is row-major, orthonormal with
 * determinant +1 (checked to 1e-5); scale > 0. */
typedef struct ssm_similarity {
  double scale;
  double rotation[9];
  double translation[3];
} ssm_similarity;

/* Writes the instance T(mean + P b) into out_points (3m floats). `weights` holds
 * weight_count <= d shape weights b (the rest are 0; weights may be NULL when weight_count is
 * 0: the mean shape). transform NULL = identity. The caller owns all buffers.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, INVALID_ARGUMENT (weight_count > d, bad
 * transform, or a transform / weights that put a point outside the float range, e.g. scale
 * 1e300: the message names the point and the transform, and out_points is all NaN),
 * SSM_ERROR_NON_FINITE (NaN or infinite weights), SSM_ERROR_BUFFER_TOO_SMALL
 * (out_float_count < 3m).
 * Thread-safe (for distinct output buffers). May allocate: no. */
SSM_API ssm_status ssm_model_instance(const ssm_model* model, const float* weights,
                                      size_t weight_count, const ssm_similarity* transform,
                                      float* out_points, size_t out_float_count);

typedef enum ssm_pose {
  SSM_POSE_NONE = 0,       /* the points are in the model's frame */
  SSM_POSE_RIGID = 1,      /* estimate rotation + translation with the weights */
  SSM_POSE_SIMILARITY = 2  /* estimate scale, rotation and translation with the weights */
} ssm_pose;

typedef struct ssm_project_options {
  size_t struct_size;      /* sizeof(ssm_project_options); set by the _default() function */
  double noise_variance;   /* sigma^2 (model units^2, e.g. mm^2) of the Mahalanobis prior: minimise
                              sum |T(S(b))_j - x_j|^2 + sigma^2 sum b_k^2 / lambda_k (in the model
                              frame). 0 = plain least squares, eq. 4.11 (default) */
  ssm_pose pose;           /* default SSM_POSE_NONE */
  uint32_t max_iterations; /* pose/weights alternations when pose != NONE (default 100) */
  double tolerance;        /* stop when the objective drops by less than this fraction
                              (default 1e-10) */
} ssm_project_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_model_project_options_default(ssm_project_options* options);

/* The result of ssm_model_project() besides the weights. */
typedef struct ssm_projection {
  size_t struct_size;        /* set by the caller to sizeof(ssm_projection) */
  ssm_similarity transform;  /* model frame -> the points' frame (identity for SSM_POSE_NONE) */
  double rms_residual;       /* RMS distance between T(S(b)) and the points at their ids */
  double mahalanobis;        /* sqrt(sum_k b_k^2 / lambda_k) */
  double log_density;        /* log N(b; 0, diag(lambda)) of the d weights */
  uint32_t iterations;       /* alternations done (1 for SSM_POSE_NONE) */
  uint32_t converged;        /* 1 when the tolerance was met (always for SSM_POSE_NONE) */
} ssm_projection;

/* Projects a shape onto the model: the weights b (and, with options->pose, the transform T)
 * that best explain `point_count` points. point_ids NULL: a complete shape, point_count == m,
 * in vertex order. Otherwise point_ids[j] (distinct, < m) is the vertex that points[3j..3j+2]
 * observes: a partial shape; with fewer than d/3 points set noise_variance > 0.
 * out_weights receives d weights (weight_count >= d). options NULL = defaults;
 * out_projection may be NULL. The caller owns all buffers.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, INVALID_ARGUMENT (counts, ids, options, an
 * underdetermined system), SSM_ERROR_NON_FINITE, SSM_ERROR_BUFFER_TOO_SMALL (weight_count),
 * SSM_ERROR_VERSION_MISMATCH (struct sizes). Not thread-safe for the same model (it uses the
 * model's workspace). May allocate: no. */
SSM_API ssm_status ssm_model_project(ssm_model* model, const float* points,
                                     const uint32_t* point_ids, size_t point_count,
                                     const ssm_project_options* options, float* out_weights,
                                     size_t weight_count, ssm_projection* out_projection);

/* ---- The cranial template: measurements -> the most plausible healthy shape --------------- */

/* The child's sex, for the WHO head-circumference band (ssm_template_options.sex). */
#define SSM_SEX_UNKNOWN 0u
#define SSM_SEX_FEMALE 1u
#define SSM_SEX_MALE 2u

/* The band of the template's skin-level head circumference among the WHO 2006 head
 * circumference-for-age centiles (the who_band field of both template results). */
#define SSM_WHO_BAND_UNKNOWN 0   /* no age and sex given, or the head indices were not measured */
#define SSM_WHO_BAND_BELOW_P3 1  /* below the 3rd centile */
#define SSM_WHO_BAND_P3_TO_P97 2 /* 3rd to 97th centile (both included) */
#define SSM_WHO_BAND_ABOVE_P97 3 /* above the 97th centile */

/* The head indices both template results append (their definitions, on the template's mesh,
 * from its exact landmark surface points porion_left, porion_right, nasion, occiput; the model
 * frame, mm): the head frame of those landmarks (origin the porion midpoint, lateral towards
 * porion_left, up the normal of the porion-nasion plane, forward = up x lateral); max_width the
 * distance of the two mesh vertices extreme along lateral (euryons); on the mid-sagittal
 * section (the plane through the origin normal to lateral) the glabella, its most anterior
 * point, and the opisthocranion, the point farthest from it: max_length their distance;
 * the head circumference the perimeter of the closed section through glabella and
 * opisthocranion that contains lateral; on it the two diagonals through the midpoint of
 * glabella-opisthocranion at +-30 deg from that line, CVAI = 100 |d1 - d2| / max(d1, d2).
 * Computed in the model's memory reserved at open (the call still allocates nothing); a model
 * without triangles or without a closed circumference section leaves indices_measured 0. */

/* The three caliper measurements (thesis Sec. 6.4), in this order, at the skin in mm:
 * width between the entries of both auditory canals (porion to porion), nasion to occiput,
 * and the height of the vertex above the midpoint of the line between the auditory canals. */
#define SSM_MEASUREMENT_COUNT 3
/* The caliper's contact points: porion_left, porion_right, nasion, occiput, vertex. */
#define SSM_CONTACT_COUNT 5

typedef struct ssm_template_options {
  size_t struct_size;           /* sizeof(ssm_template_options); set by the _default() function */
  double soft_tissue_mm[SSM_CONTACT_COUNT]; /* skin to bone per contact point (default 3 mm at
                                   each: an assumption, no norm here measures it) */
  double measurement_sd_mm;     /* SD of one reading: how much a measurement may be traded for
                                   plausibility (default 0.25) */
  double min_mm[SSM_MEASUREMENT_COUNT]; /* accepted skin-level range; outside it:
                                   SSM_ERROR_IMPLAUSIBLE (default: infant norms +- 5 SD) */
  double max_mm[SSM_MEASUREMENT_COUNT];
  uint32_t estimate_scale;      /* 1: the head's size is free (similarity models; default) */
  double log_scale_sd;          /* prior SD of log(scale); 0 = flat (default) */
  uint32_t max_iterations;      /* Levenberg-Marquardt iterations, all smooth-maximum
                                   temperatures together (default 200) */
  double tolerance;             /* relative objective decrease to stop at (default 1e-9) */
  double max_residual_mm;       /* a measurement missed by more: IMPLAUSIBLE (default 2) */
  double max_mahalanobis;       /* shape weights further from the mean: IMPLAUSIBLE (default 5) */
  /* Appended (ABI 1.x, older callers' smaller struct_size gets these defaults): the age and
   * sex, for the WHO band of the template's head circumference and the prior conditioned on
   * them (ssm_template_result.age_prior_applied: size and proportions from the norms at that
   * age and sex). Both or neither (neither: the plain prior, as before): */
  int32_t age_months;           /* whole months 1..24 (the WHO table), or -1 unknown (default) */
  uint32_t sex;                 /* SSM_SEX_UNKNOWN (default), SSM_SEX_FEMALE, SSM_SEX_MALE */
} ssm_template_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_template_options_default(ssm_template_options* options);

typedef struct ssm_template_result {
  size_t struct_size;                         /* set by the caller to sizeof(ssm_template_result) */
  double skin_mm[SSM_MEASUREMENT_COUNT];      /* the inputs */
  double bone_mm[SSM_MEASUREMENT_COUNT];      /* after the soft tissue at both ends */
  double fitted_mm[SSM_MEASUREMENT_COUNT];    /* the template's own measurements */
  double residual_mm[SSM_MEASUREMENT_COUNT];  /* fitted - bone */
  double scale;                               /* of the template relative to the model mean */
  double mahalanobis;                         /* of the shape weights */
  uint32_t vertex_id;                         /* the template vertex that is the vertex */
  uint32_t iterations;
  uint32_t converged;
  /* Appended (ABI 1.x; a caller of the first layout gets the fields above): the head
   * indices (definitions above SSM_MEASUREMENT_COUNT), bone level unless named skin. */
  double head_circumference_bone_mm;
  double head_circumference_skin_mm; /* bone + 2 pi x the mean of soft_tissue_mm: the tape's */
  double cvai_percent;               /* cranial vault asymmetry index, % */
  double max_width_mm;               /* euryon to euryon */
  double max_length_mm;              /* glabella to opisthocranion */
  double indices_cephalic_index;     /* 100 max_width_mm / max_length_mm */
  /* The WHO 2006 head circumference-for-age centiles for the options' age and sex, mm (0 when
   * who_band is SSM_WHO_BAND_UNKNOWN), and the band of head_circumference_skin_mm. */
  double who_p3_mm;
  double who_p50_mm;
  double who_p97_mm;
  uint32_t indices_measured;         /* 1: the fields above hold values; 0: not measurable */
  int32_t who_band;                  /* SSM_WHO_BAND_* */
  /* Appended (ABI 1.x): the prior conditioned on the options' age and sex (age_prior_applied
   * 1; else 0 and the fields 0). The prior N(0, I) of the shape weights times Gaussian factors
   * on the template's own head circumference (WHO 2006 at that age and sex: its 50th centile
   * and SD = (P97 - P3) / 3.7616, at the skin, minus 2 pi soft tissue) and cephalic index
   * (100 head_breadth / head_length; the normative growth curve's mean at that age and sex, SD
   * 6.3 of the infant norms). Breadth and length norms derived from both through the model
   * mean's outline (skin level, mean and SD): the accepted ranges of those readings, +- 5 SD. */
  double prior_head_circumference_mm;
  double prior_head_circumference_sd_mm;
  double prior_cephalic_index;
  double prior_cephalic_index_sd;
  double prior_head_breadth_mm;
  double prior_head_breadth_sd_mm;
  double prior_head_length_mm;
  double prior_head_length_sd_mm;
  double prior_template_cephalic_index; /* the template's 100 head_breadth / head_length */
  uint32_t age_prior_applied;
} ssm_template_result;

/* The most plausible shape under the model with the given measurements: the weights b and
 * scale s minimising sum_i (s g_i(b) - m_i)^2 / sd^2 + sum_k b_k^2 / lambda_k (bone-level m_i).
 * The model needs landmarks porion_left, porion_right, nasion and occiput (SSM_ERROR_NOT_FOUND
 * names a missing one). out_weights: d floats (weight_count >= d). out_vertices (3m floats,
 * the template s (mean + P b) in the model frame, mm) and out_sd (m floats: per vertex the
 * posterior standard deviation of its position, mm) may be NULL. options NULL = defaults;
 * out_result may be NULL. The caller owns all buffers.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, NON_FINITE, IMPLAUSIBLE (a measurement
 * outside its range, no bone left after the soft tissue, or a combination no plausible shape
 * has - the message names the measurement and the range), INVALID_ARGUMENT (an option not
 * finite or out of range, named: soft_tissue_mm in [0, 30), measurement_sd_mm in (0, 100],
 * log_scale_sd in [0, 10], tolerance in [0, 0.5], max_residual_mm and max_mahalanobis in
 * (0, 1000], 0 <= min_mm < max_mm <= 1e4, max_iterations >= 1, estimate_scale 0 or 1,
 * age_months -1 or 1..24 and sex one of SSM_SEX_*, both given or neither),
 * BUFFER_TOO_SMALL, NOT_CONVERGED, VERSION_MISMATCH (struct sizes). On error no output buffer
 * is written except out_result. out_result's head indices (above) are of the template, also
 * when out_vertices is NULL. Not thread-safe for the same model (it uses the model's
 * workspace). May allocate: no. */
SSM_API ssm_status ssm_template_from_measurements(ssm_model* model,
                                                  const double measurements_mm[SSM_MEASUREMENT_COUNT],
                                                  const ssm_template_options* options,
                                                  float* out_weights, size_t weight_count,
                                                  float* out_vertices, size_t vertex_float_count,
                                                  float* out_sd, size_t sd_count,
                                                  ssm_template_result* out_result);

/* ---- The measurement registry: every caliper and tape measurement a template can use ------ */

/* Ids (stable, append-only) of the registry's measurements. Definitions on a model instance in
 * the head frame of its landmarks (origin o the porion midpoint; up the unit normal of the
 * porion-nasion plane towards the vertex; forward in that plane, perpendicular to the porion
 * line, towards the nasion; lateral = forward x up along the porion line, towards porion_left on
 * the shipped model - a right-handed frame):
 *   0 porion_width        po-po             |porion_left - porion_right|
 *   1 nasion_occiput      n-occiput         |nasion - occiput|
 *   2 vertex_height       po-v              max_v (x_v - o) . up
 *   3 head_breadth        eu-eu             extent of the vertices along lateral
 *   4 head_length         g-op              extent of the vertices along forward
 *   5 head_circumference  OFC (tape)        perimeter of the convex hull of the vertices
 *                                           projected onto the lateral-forward plane
 * ssm_measurement_describe() gives the anatomical definition, instrument, skin contacts and
 * reading SD of each. */
#define SSM_MEASUREMENT_PORION_WIDTH 0
#define SSM_MEASUREMENT_NASION_OCCIPUT 1
#define SSM_MEASUREMENT_VERTEX_HEIGHT 2
#define SSM_MEASUREMENT_HEAD_BREADTH 3
#define SSM_MEASUREMENT_HEAD_LENGTH 4
#define SSM_MEASUREMENT_HEAD_CIRCUMFERENCE 5
/* Room for the measurements of one set in ssm_template_set_result (>= the registry's count). */
#define SSM_MEASUREMENT_SET_MAX 16

typedef enum ssm_instrument {
  SSM_INSTRUMENT_SPREADING_CALIPER = 0,
  SSM_INSTRUMENT_SLIDING_CALIPER = 1,
  SSM_INSTRUMENT_TAPE = 2
} ssm_instrument;

typedef struct ssm_measurement_info {
  size_t struct_size;        /* set by the caller to sizeof(ssm_measurement_info) */
  int32_t id;
  const char* name;          /* "head_circumference": NUL-terminated, static */
  const char* abbreviation;  /* anthropometric landmarks (Farkas / Martin): "g-op", ... */
  const char* anatomical;    /* the definition in anthropometric terms */
  const char* on_model;      /* the definition on a model instance */
  ssm_instrument instrument;
  const char* instrument_name; /* "spreading_caliper", "sliding_caliper", "tape" */
  uint32_t skin_contacts;    /* caliper contacts on the skin; 0 for the tape */
  double soft_tissue_factor; /* bone = skin - factor * soft tissue: contacts, or 2 pi (tape) */
  double reading_sd_mm;      /* SD of one reading (an assumption: 0.5 caliper, 1.0 tape) */
  double min_mm, max_mm;     /* accepted skin-level range (infant norms +- 5 SD) */
  uint32_t version;          /* of the definition on the model */
} ssm_measurement_info;

/* *out_count: the number of registry measurements; their ids are 0 .. count - 1.
 * Errors: SSM_ERROR_NULL_ARGUMENT. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_measurement_count(size_t* out_count);
/* Fills *out_info (whose struct_size the caller sets) for measurement `id`. Errors:
 * SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_NOT_FOUND (unknown id), SSM_ERROR_VERSION_MISMATCH.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_measurement_describe(int32_t id, ssm_measurement_info* out_info);
/* *out_id: the id of the measurement called `name`. Errors: SSM_ERROR_NULL_ARGUMENT,
 * SSM_ERROR_NOT_FOUND. Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_measurement_find(const char* name, int32_t* out_id);

/* One reading: a registry id, its value at the skin (mm) and its SD (mm; 0 = the registry's
 * reading SD). */
typedef struct ssm_measurement_value {
  int32_t id;
  double value_mm;
  double sd_mm;
} ssm_measurement_value;

typedef struct ssm_template_set_options {
  size_t struct_size;       /* sizeof(ssm_template_set_options); set by the _default() function */
  double soft_tissue_mm;    /* skin to bone at every contact (default 3 mm: an assumption) */
  uint32_t estimate_scale;  /* 1: the head's size is free (default) */
  double log_scale_sd;      /* prior SD of log(scale); 0 = flat (default) */
  uint32_t max_iterations;  /* default 200 */
  double tolerance;         /* default 1e-9 */
  double max_residual_mm;   /* a measurement missed by more: IMPLAUSIBLE (default 2) */
  double max_mahalanobis;   /* default 5 */
  uint32_t head_frame;      /* 1: out_vertices in the template's head frame (x, y, z along
                               lateral, forward, up from the porion midpoint); 0: the model
                               frame (default). out_sd is the model frame's either way
                               (the frame's own uncertainty is not in it). */
  /* Appended (ABI 1.x): as in ssm_template_options, both or neither: the WHO band and the
   * prior conditioned on age and sex; with them, the accepted ranges of head_circumference,
   * head_breadth and head_length are their norms' at that age and sex (+- 5 SD), and
   * value_count may be 0 or 1 (0: the template of the age and sex's mean). */
  int32_t age_months;       /* whole months 1..24, or -1 unknown (default) */
  uint32_t sex;             /* SSM_SEX_UNKNOWN (default), SSM_SEX_FEMALE, SSM_SEX_MALE */
} ssm_template_set_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_template_set_options_default(ssm_template_set_options* options);

typedef struct ssm_template_set_result {
  size_t struct_size;       /* set by the caller to sizeof(ssm_template_set_result) */
  uint32_t count;           /* of the readings, in their order: */
  int32_t id[SSM_MEASUREMENT_SET_MAX];
  double skin_mm[SSM_MEASUREMENT_SET_MAX];
  double bone_mm[SSM_MEASUREMENT_SET_MAX];
  double sd_mm[SSM_MEASUREMENT_SET_MAX];      /* the SD used */
  double fitted_mm[SSM_MEASUREMENT_SET_MAX];  /* the template's own measurement */
  double residual_mm[SSM_MEASUREMENT_SET_MAX];
  /* Every registry measurement of the template (bone level), by id (unused entries 0). */
  double template_mm[SSM_MEASUREMENT_SET_MAX];
  /* The template's landmarks porion_left, porion_right, nasion, occiput (exact surface points,
   * 3 each) and its head frame: origin (the porion midpoint), lateral, forward, up (unit
   * vectors, the right-handed frame above); all in the model frame, mm. */
  double landmarks_mm[12];
  double head_frame[12];
  double cephalic_index;    /* 100 head_breadth / head_length of the template (registry's) */
  double scale;
  double mahalanobis;
  uint32_t iterations;
  uint32_t converged;
  /* Appended (ABI 1.x; a caller of the first layout gets the fields above): the head
   * indices (definitions above SSM_MEASUREMENT_COUNT), bone level unless named skin. */
  double head_circumference_bone_mm;
  double head_circumference_skin_mm; /* bone + 2 pi x soft_tissue_mm: the tape's */
  double cvai_percent;               /* cranial vault asymmetry index, % */
  double max_width_mm;               /* euryon to euryon */
  double max_length_mm;              /* glabella to opisthocranion */
  double indices_cephalic_index;     /* 100 max_width_mm / max_length_mm */
  /* The WHO 2006 head circumference-for-age centiles for the options' age and sex, mm (0 when
   * who_band is SSM_WHO_BAND_UNKNOWN), and the band of head_circumference_skin_mm. */
  double who_p3_mm;
  double who_p50_mm;
  double who_p97_mm;
  uint32_t indices_measured;         /* 1: the fields above hold values; 0: not measurable */
  int32_t who_band;                  /* SSM_WHO_BAND_* */
  /* Appended (ABI 1.x): the prior conditioned on the options' age and sex (age_prior_applied
   * 1; else 0 and the fields 0). The prior N(0, I) of the shape weights times Gaussian factors
   * on the template's own head circumference (WHO 2006 at that age and sex: its 50th centile
   * and SD = (P97 - P3) / 3.7616, at the skin, minus 2 pi soft tissue) and cephalic index
   * (100 head_breadth / head_length; the normative growth curve's mean at that age and sex, SD
   * 6.3 of the infant norms). Breadth and length norms derived from both through the model
   * mean's outline (skin level, mean and SD): the accepted ranges of those readings, +- 5 SD. */
  double prior_head_circumference_mm;
  double prior_head_circumference_sd_mm;
  double prior_cephalic_index;
  double prior_cephalic_index_sd;
  double prior_head_breadth_mm;
  double prior_head_breadth_sd_mm;
  double prior_head_length_mm;
  double prior_head_length_sd_mm;
  double prior_template_cephalic_index; /* the template's 100 head_breadth / head_length */
  uint32_t age_prior_applied;
} ssm_template_set_result;

/* The most plausible shape with any two or more distinct registry measurements: as
 * ssm_template_from_measurements, with sum_i (s g_i(b) - m_i)^2 / sd_i^2 over the given
 * readings (each weighted by its SD; the posterior SD out_sd reflects which were given), and
 * with an age and sex the prior's factors (ssm_template_set_result.age_prior_applied).
 * values: value_count (2 .. registry count; with an age and sex 0 .. registry count, values
 * may then be NULL for 0) readings. Errors: as
 * ssm_template_from_measurements, plus INVALID_ARGUMENT for fewer than two readings, an
 * unknown or repeated id, or an SD outside [0, 100]; IMPLAUSIBLE names the measurement
 * outside its registry range. Not thread-safe for the same model. May allocate: no. */
SSM_API ssm_status ssm_template_from_measurement_set(ssm_model* model,
                                                     const ssm_measurement_value* values,
                                                     size_t value_count,
                                                     const ssm_template_set_options* options,
                                                     float* out_weights, size_t weight_count,
                                                     float* out_vertices,
                                                     size_t vertex_float_count, float* out_sd,
                                                     size_t sd_count,
                                                     ssm_template_set_result* out_result);

/* ---- Scan -> template: the model fitted to a surface or a point cloud (Alg. 6.1) ---------- */

/* ssm_fit_options.mahalanobis_policy: what a fitted shape beyond max_mahalanobis gets. */
#define SSM_FIT_REFUSE 0u    /* SSM_ERROR_IMPLAUSIBLE, out_result filled (verdict IMPLAUSIBLE) */
#define SSM_FIT_CONSTRAIN 1u /* fitted again with the noise raised by sqrt(2) at a time (at most
                                16 times) until within the bound: verdict CONSTRAINED */
/* ssm_fit_result.verdict */
#define SSM_FIT_PLAUSIBLE 0u
#define SSM_FIT_CONSTRAINED 1u  /* within the bound only at a stronger prior: a warning */
#define SSM_FIT_IMPLAUSIBLE 2u  /* beyond the bound: refused */

typedef struct ssm_fit_options {
  size_t struct_size;       /* sizeof(ssm_fit_options); set by the _default() function */
  double noise_sd_mm;       /* residual noise of the scan: the Mahalanobis prior's weight is
                               noise_sd^2 / m. Default 0: the model's own, probabilistic PCA's
                               (total_variance - sum of the kept variances) / (n - 1 - d), n
                               training shapes, d modes (7.2 mm for the shipped cranial model;
                               1 mm for a model that kept every direction) */
  uint32_t estimate_scale;  /* 1: fit a similarity (default); 0: rigid pose */
  uint32_t max_iterations;  /* Gauss-Newton steps (default 60) */
  double tolerance;         /* relative change of the energy to stop at (default 1e-4) */
  uint32_t coarse_points;   /* targets with more points start on an even subsample of this
                               size, then all points (default 8000; 0 = always all) */
  /* Appended in 1.x (an older, smaller struct_size gets the defaults below). */
  double max_mahalanobis;   /* plausibility bound on the fitted shape, SD; default 0: the larger
                               of 5 (the template's bound) and the 99.9 % chi quantile for the
                               model's d modes (6.14 for d = 15); at most 1000 */
  uint32_t mahalanobis_policy;  /* SSM_FIT_REFUSE (default) or SSM_FIT_CONSTRAIN */
  uint32_t skin;            /* 1: the target is skin (a 3D head scan); the bone instance is
                               fitted with its surface moved out along the vertex normals by
                               the soft tissue; the outputs are the bone (default 0) */
  const float* soft_tissue_mm;  /* with skin: m thicknesses (mm, in [0, 30)) per model vertex,
                                   or NULL for the built-in per-region table (3 mm in every
                                   region of the cranial model: an assumption) */
  size_t soft_tissue_count;     /* m, or 0 with NULL */
  /* Appended in 1.x: a target in any pose, units and partial overlap. */
  uint32_t align;           /* 1 (default): pose-free start - the target's principal axes
                               matched to the model's in all 24 proper ways (plus no turn), at
                               3 sizes, each scored by a few steps of trimmed ICP with normals on
                               the model's support; the best few refined. The plain start (no
                               turn) is always fitted; the best candidate's fit replaces it
                               only when it scores clearly better (below 0.8 x its truncated
                               symmetric distance): the target may be in any rigid pose and
                               position, and one facing like the model fits as with align 0.
                               0: centroids and RMS radii only (the target must face roughly
                               like the model) */
  double target_units_mm;   /* millimetres per target unit: 0 (default) detects 1 (mm), 10
                               (cm) or 1000 (m) from the target's size against the model's; > 0
                               as given (<= 1e6). The fit runs in mm; transform and vertices
                               are returned in target units */
  uint32_t robust;          /* 1 (default): pairs with anatomy the model does not cover pull
                               nothing - a target point whose closest model point is on the
                               model's open boundary, beyond the robust bound (3 x 1.4826 x the
                               median model -> target distance, at least 2 mm, only ever
                               tightening; pulls fade over its outer half) or with normals more
                               than 60 degrees apart, and a model vertex whose partner is on the
                               target's open boundary, beyond the bound or facing away. Each
                               direction is renormalised over its pulling pairs; out_result
                               counts the target points left out by reason. 0: every pair */
  uint32_t landmark_count;  /* 0 (default) or 3: landmarks[] holds porion left, porion right
                               and nasion (x y z each, target units), e.g. the caliper end
                               points or points picked in the scanner software. They replace
                               the automatic start (the similarity taking the mean's three
                               landmarks onto them) and stay as soft constraints: the energy
                               gains landmark_weight x their mean squared distance (mm^2) */
  double landmarks[9];
  double landmark_weight;   /* default 0.05 (a 5 mm landmark error costs about what a 1 mm
                               RMS surface residual does); in [0, 1e6] */
} ssm_fit_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT.
 * Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_fit_options_default(ssm_fit_options* options);

/* Distances of one direction of a fit (thesis Table 6.1), weighted by vertex area (mesh
 * samples) or equally (point-cloud samples). */
typedef struct ssm_fit_distances {
  double mean;
  double median;
  double rms;
  double max;
  double weight;             /* total weight of the samples */
  double fraction_above[3];  /* weight fraction farther than 2, 3 and 4 mm */
  uint32_t sample_count;
} ssm_fit_distances;

typedef struct ssm_fit_result {
  size_t struct_size;                 /* set by the caller to sizeof(ssm_fit_result) */
  ssm_similarity transform;           /* model frame -> the target's frame */
  double energy;                      /* eq. 6.2 + prior at the last evaluated iterate, mm^2 */
  double mahalanobis;                 /* of the shape weights */
  uint32_t iterations;
  uint32_t converged;
  ssm_fit_distances model_to_target;  /* ROI vertices of the fitted instance -> target */
  ssm_fit_distances target_to_model;  /* every target point -> the fitted surface */
  double average_symmetric;           /* weighted mean over both sides */
  double rms_symmetric;
  double max_symmetric;
  /* Appended in 1.x (written only when struct_size has room for them). */
  double noise_sd_mm;                 /* the prior's noise finally used (mm) */
  double max_mahalanobis;             /* the bound applied (SD) */
  uint32_t verdict;                   /* SSM_FIT_PLAUSIBLE, _CONSTRAINED or _IMPLAUSIBLE */
  uint32_t constrain_steps;           /* times the noise was raised (SSM_FIT_CONSTRAIN) */
  /* Appended in 1.x: units, start and how much of the target was used. */
  double target_units_mm;             /* mm per target unit the fit used */
  uint32_t units_detected;            /* 1: detected from the size (target_units_mm 0) */
  uint32_t alignment_hypotheses;      /* start poses tried (0: align off, or landmarks) */
  uint32_t alignment_chosen;          /* 0: no turn; 1-24: a principal-axis match; 100: the
                                         landmarks */
  /* Target points at the fitted instance (full pairing): those that pull, and why the rest
   * do not. */
  uint32_t target_used;
  uint32_t target_outside_roi;        /* closest model point outside the ROI */
  uint32_t target_on_model_boundary;  /* ... on the model's open boundary: anatomy the model
                                         does not cover (face, skull base, neck) */
  uint32_t target_beyond_bound;       /* farther than robust_bound_mm */
  uint32_t target_normal_mismatch;    /* normals more than 60 degrees apart (an inner table,
                                         a table under the head) */
  double target_used_fraction;        /* weight (area) fraction of the target that pulls */
  double model_used_fraction;         /* weight fraction of the model's vertices that pull */
  double robust_bound_mm;             /* the distance bound at the end (0: robust off) */
  double landmark_rms_mm;             /* with landmarks: RMS distance of the fitted instance's
                                         landmarks to the given ones (mm); else 0 */
} ssm_fit_result;

/* Fits the model to a scan: the shape weights b and similarity T minimising the symmetric
 * squared surface distance of eq. 6.2 between T(mean + P b) and the target, plus the
 * Mahalanobis prior, by Gauss-Newton steps on pose and shape with point-to-plane pairs
 * (src/fit/surface_fitter.h has the details). The target may be in any rigid pose and in mm,
 * cm or m (options align, target_units_mm), and may have much more than the model covers, or
 * holes (options robust). target_positions: 3 x point_count floats (target units);
 * target_triangles: 3 x triangle_count vertex ids, or NULL with triangle_count 0 for a point
 * cloud. roi: roi_count == m bytes, nonzero = model vertex in the region of interest (e.g. the
 * unaffected regions), or NULL with roi_count 0 for all. out_weights: d floats (weight_count
 * >= d). out_vertices: 3m floats, the fitted instance in the target's frame, or NULL.
 * options NULL = defaults; out_result may be NULL. The caller owns all buffers.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, INVALID_ARGUMENT (empty target, ids out of
 * range, roi_count != m, an empty ROI, a target without area, an option out of range - named,
 * estimate_scale other than 0 or 1 -, a coordinate beyond +-1e9 mm, fewer than 3 distinct
 * target points, points on a line), IMPLAUSIBLE (points on a plane: 100 times flatter than the
 * model's mean; a fitted similarity scale outside [0.5, 2]: another object or other units),
 * NON_FINITE (a coordinate, or a result that is not finite), BUFFER_TOO_SMALL (outputs, or a
 * target larger than the capacity the model was opened with: "target has N points, the model
 * was opened for at most M"), UNSUPPORTED (a model without triangles or opened without fit
 * capacity), NOT_CONVERGED (the outputs hold the last iterate), VERSION_MISMATCH (struct
 * sizes), IMPLAUSIBLE also for a fitted shape beyond max_mahalanobis (SSM_FIT_REFUSE, or
 * SSM_FIT_CONSTRAIN out of steps): out_result is filled (verdict SSM_FIT_IMPLAUSIBLE, the
 * distance and the bound), the weights and vertices are not written. On other errors no output
 * is written (src/fit/surface_fitter.h has the bounds).
 * The closest-point pairings run on the context's worker threads (ssm_context_options
 * thread_count); the results are the same bits for any thread count.
 * Not thread-safe for the same context (it uses the model's workspace and the context's
 * threads). May allocate: no. */
SSM_API ssm_status ssm_fit_surface(ssm_model* model, const float* target_positions,
                                   size_t point_count, const uint32_t* target_triangles,
                                   size_t triangle_count, const uint8_t* roi, size_t roi_count,
                                   const ssm_fit_options* options, float* out_weights,
                                   size_t weight_count, float* out_vertices,
                                   size_t vertex_float_count, ssm_fit_result* out_result);

/* ---- Shape from X-ray projections (thesis Sec. 7.2, eq. 7.1; docs/xray.md) --------------- */

/* ssm_xray_target.kind: what a target image holds (width x height of its camera). */
#define SSM_XRAY_SILHOUETTE 0u /* uint8_t: nonzero = inside the silhouette */
#define SSM_XRAY_THICKNESS 1u  /* float: a thickness image; > 0 = inside (NaN refused) */
#define SSM_XRAY_EDGES 2u      /* uint8_t edge map (e.g. ssm_canny_edges): the silhouette is the
                                  region its closed edges enclose, gaps up to 2 edge_gap closed */

typedef struct ssm_xray_target {
  const void* pixels;          /* the image, row major; the caller's, not copied */
  size_t pixel_count;          /* >= width x height of the view's camera */
  uint32_t kind;               /* SSM_XRAY_SILHOUETTE, _THICKNESS or _EDGES */
  uint32_t edge_gap;           /* SSM_XRAY_EDGES only (else ignored) */
} ssm_xray_target;

/* The most views and pyramid levels of one fit. */
#define SSM_XRAY_MAX_VIEWS 2u
#define SSM_XRAY_MAX_LEVELS 8u

typedef struct ssm_xray_fit_options {
  size_t struct_size;          /* sizeof(ssm_xray_fit_options); set by the _default() function */
  uint32_t modes;              /* leading modes fitted (default 8, at most d; 0 only with the
                                  pose or the intrinsics fitted) */
  uint32_t levels;             /* pyramid levels, 1 .. SSM_XRAY_MAX_LEVELS (default 3) */
  uint32_t max_iterations_per_level; /* default 30 */
  double start_interval;       /* the search interval's half-width h, SDs (default 1) */
  double min_interval;         /* a level ends when h falls below this (default 0.05) */
  double max_mahalanobis;      /* b is kept inside this Mahalanobis ball, SDs (default 3) */
  uint32_t fit_pose;           /* 1: also a rigid correction of the given transform, about the
                                  centroid of the transformed mean (default 0: T as given) */
  double pose_translation_mm;  /* its step per unit of h: translation per axis (default 5) */
  double pose_rotation_rad;    /* and rotation per axis (default 0.05) */
  uint32_t fit_intrinsics;     /* 1: also the intrinsics K of every view (default 0): the
                                  source-detector distance (the detector moves along its normal)
                                  and the principal point (it slides in its plane); the source
                                  and the detector's orientation stay */
  double intrinsic_distance_mm;  /* distance step per unit of h (default 20) */
  double intrinsic_principal_px; /* principal-point step per unit of h, pixels (default 4) */
} ssm_xray_fit_options;

/* Fills *options with the defaults and sets struct_size. Errors: SSM_ERROR_NULL_ARGUMENT. */
SSM_API ssm_status ssm_xray_fit_options_default(ssm_xray_fit_options* options);

typedef struct ssm_xray_fit_result {
  size_t struct_size;          /* set by the caller to sizeof(ssm_xray_fit_result) */
  ssm_similarity transform;    /* the fitted T (the given one without fit_pose) */
  double pose[6];              /* its correction: translation (mm), rotation vector (rad) */
  double intrinsics[SSM_XRAY_MAX_VIEWS][3]; /* per view: the source-detector distance's change
                                  (mm) and the principal point's (u, v pixels); 0 unfitted */
  ssm_camera cameras[SSM_XRAY_MAX_VIEWS];  /* per view the camera with the fitted K (the given
                                  one without fit_intrinsics); struct_size sizeof(ssm_camera) */
  double start_rms_px;         /* RMS contour distance at the start, full resolution, all views */
  double end_rms_px;           /* fitted */
  double contour_distance_px2; /* D of eq. 7.3 summed over the views, fitted (pixels^2) */
  double mahalanobis;          /* of the fitted b, SDs */
  uint32_t view_count;
  uint32_t evaluations;        /* instances projected */
  uint32_t iterations;         /* search iterations over all levels */
  uint32_t converged;          /* 1: every level ended with h below min_interval; 0: some level
                                  stopped at max_iterations_per_level (the fit is still returned) */
} ssm_xray_fit_result;

/* The workspace bytes ssm_xray_fit() needs for this model, these cameras (view_count of them,
 * 1 .. SSM_XRAY_MAX_VIEWS) and options (NULL = defaults): the target pyramids, one rendered
 * silhouette, the distance images and one instance. Errors: SSM_ERROR_NULL_ARGUMENT,
 * INVALID_HANDLE, VERSION_MISMATCH, INVALID_ARGUMENT (as ssm_xray_fit), UNSUPPORTED (a model
 * without triangles). Thread-safe. May allocate: no. */
SSM_API ssm_status ssm_xray_fit_workspace_bytes(const ssm_model* model, const ssm_camera* cameras,
                                                size_t view_count,
                                                const ssm_xray_fit_options* options,
                                                size_t* out_bytes);

/* Fits the model to one or two calibrated projections (thesis eq. 7.1): the shape weights b of
 * S(b, T), and with the options a rigid correction of T and the intrinsics K of each view,
 * that minimise the contour distance D (eq. 7.3) between the instance's projected silhouettes
 * (its triangles filled in each camera) and the targets', by the interval-based search of
 * Sec. 7.2 on an image pyramid, coarse first. cameras / targets: view_count each (the target
 * of view v has cameras[v].width x height pixels). transform: the model frame -> the scene
 * (NULL = identity). start: start_count <= modes weights (the rest 0; NULL with 0: the mean).
 * workspace: ssm_xray_fit_workspace_bytes() bytes of the caller's (any alignment; one fit at a
 * time per workspace). out_weights: weight_count >= modes floats. out_vertices: 3m floats, the
 * fitted instance in the scene, or NULL. out_result may be NULL.
 * Errors: SSM_ERROR_NULL_ARGUMENT, INVALID_HANDLE, VERSION_MISMATCH, INVALID_ARGUMENT (named:
 * view_count, a camera, an empty target silhouette, a target kind, an option out of range,
 * too many start weights, a bad transform), NON_FINITE (a thickness pixel, a start weight),
 * BUFFER_TOO_SMALL (workspace, a target's pixel_count, outputs), UNSUPPORTED (no triangles).
 * On an error no output is written (but out_weights when the fitted instance itself is
 * outside the float range). Thread-safe (distinct workspaces and outputs).
 * May allocate: no. */
SSM_API ssm_status ssm_xray_fit(const ssm_model* model, const ssm_camera* cameras,
                                const ssm_xray_target* targets, size_t view_count,
                                const ssm_similarity* transform, const float* start,
                                size_t start_count, const ssm_xray_fit_options* options,
                                void* workspace, size_t workspace_bytes, float* out_weights,
                                size_t weight_count, float* out_vertices,
                                size_t vertex_float_count, ssm_xray_fit_result* out_result);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SSM_SSM_H */
