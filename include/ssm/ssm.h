/*
 * ssm.h - the flat C API of ssmkit, a statistical-shape-model kernel for surgical planning.
 *
 * This header is the specification. It compiles as C99 (-std=c99 -pedantic) and as C++.
 *
 * Conventions (apply to every function unless its comment says otherwise):
 *  - Every function returns ssm_status (0 = SSM_OK), except the few pure lookups that return a
 *    version number or a static string and cannot fail.
 *  - Handles are opaque and created/destroyed in pairs. All handles belong to an ssm_context.
 *  - Memory: the caller owns all memory. A context lives inside a block the caller provides; its
 *    size comes from ssm_context_memory_required(). The library never calls malloc after a
 *    create/open call returns; "May allocate: no" in a comment means no heap use at all.
 *  - Errors: on failure the context keeps a message naming what was wrong; ssm_last_error()
 *    returns it. Calls that fail before a context exists (NULL context, create failures) keep
 *    their message in thread-local storage, returned by ssm_last_error(NULL).
 *  - Thread-safety: functions that take a const context and pure lookups are thread-safe; a
 *    context must not be used by two threads at once unless a function says otherwise.
 *  - Options structs start with `size_t struct_size`; initialise them with their
 *    ssm_*_options_default() function, then change fields. Older callers that pass a smaller
 *    (older) struct_size keep working; new fields then take their defaults.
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
  SSM_STATUS_COUNT = 19             /* number of codes above; not a status */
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
  uint32_t thread_count;     /* worker threads for batch calls; 0 = all cores (default) */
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
 * ssm_context_destroy() returns, and is not freed by the library. *out_context points into it.
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_BUFFER_TOO_SMALL (memory_size below
 * ssm_context_memory_required), SSM_ERROR_INVALID_ARGUMENT / VERSION_MISMATCH (options).
 * On failure *out_context is set to NULL and ssm_last_error(NULL) says why.
 * Thread-safe (for distinct blocks). May allocate: no. */
SSM_API ssm_status ssm_context_create(void* memory, size_t memory_size,
                                      const ssm_context_options* options,
                                      ssm_context** out_context);

/* Destroys a context and every handle created in it; afterwards the caller may reuse or free
 * the block. Destroying twice returns SSM_ERROR_INVALID_HANDLE (the block is marked dead).
 * Errors: SSM_ERROR_NULL_ARGUMENT, SSM_ERROR_INVALID_HANDLE. Not thread-safe for the same
 * context. May allocate: no. */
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

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* SSM_SSM_H */
