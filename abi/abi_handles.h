// The handle table of the C ABI: every context, model and scene handle a caller holds is an
// encoded (slot, kind, generation) value, not a pointer. Looking a handle up never dereferences
// it, so a closed, destroyed, re-used or made-up handle is always SSM_ERROR_INVALID_HANDLE, and
// never reaches freed or re-used memory. Generations come from one process-wide counter: a
// slot's next occupant, or a context re-created in the same block, gets a handle no earlier
// handle equals.
//
// The table also refuses concurrent use: a call leases its handle (shared for calls that only
// read, exclusive for calls that use the object's workspace) and its context (shared, or
// exclusive for calls that change the context's arena), and may take one of the context's worker
// pools. A lease that conflicts with one held by another call fails with SSM_ERROR_BUSY instead
// of racing. One mutex guards the table; it is held only for the lookups, never during a call.
#pragma once

#include <cstddef>
#include <cstdint>

#include "ssm/ssm.h"

namespace ssm::abi {

// A fixed table in static memory: the number of handles that can be live at once, all contexts
// together. Registering one more fails with SSM_ERROR_OUT_OF_MEMORY.
inline constexpr size_t kHandleSlots = 4096;

enum class Kind : uint8_t { kNone = 0, kContext = 1, kModel = 2, kScene = 3 };

enum class Use : uint8_t {
  kNone,       // not leased (a context-only call's "context of the context")
  kShared,     // read-only: any number of shared leases at once
  kExclusive,  // the call changes the object or its workspace: no other lease at once
};

// The context's worker pools (ThreadPool runs one parallel_for at a time).
inline constexpr uint8_t kNoPool = 0;
inline constexpr uint8_t kFitPool = 1;    // ssm_fit_surface of every model of the context
inline constexpr uint8_t kQueryPool = 2;  // scene batch queries of every scene of the context

// Registers `object` of `kind`; models and scenes name their context's handle as `owner`
// (nullptr for contexts). Returns the handle, or nullptr when the table is full (the caller
// reports SSM_ERROR_OUT_OF_MEMORY). The handle is valid until retired.
void* register_handle(Kind kind, void* object, const void* owner);

// Whether `object` is the object of a live handle (a context about to be created over a live
// one).
bool is_live_object(const void* object);

// A call's hold on its handle (and, for models and scenes, on their context), released when it
// goes out of scope.
class Lease {
 public:
  Lease() = default;
  Lease(const Lease&) = delete;
  Lease& operator=(const Lease&) = delete;
  ~Lease() { release(); }

  // Takes `handle` of `kind` with `use`; for models and scenes also their context with
  // `context_use` and the context's `pools`. On failure records why on the calling thread
  // (naming `function` and the argument `name`) and returns NULL_ARGUMENT, INVALID_HANDLE or
  // BUSY; nothing is held then.
  ssm_status take(const void* handle, Kind kind, Use use, Use context_use, uint8_t pools,
                  const char* function, const char* name);
  // A second object of the same kind and the same context (ssm_surface_distance); the same
  // handle as the first is fine (held once).
  ssm_status take_second(const void* handle, Use use, const char* function, const char* name);

  template <typename T>
  T* object() const {
    return static_cast<T*>(object_);
  }
  template <typename T>
  T* second() const {
    return static_cast<T*>(second_object_);
  }
  ssm_context* context() const { return context_; }

  // Retires the first handle (close / destroy): it is invalid from now on, and later calls
  // with it are told it was closed. A context's retirement also retires every model and scene
  // handle of that context.
  void retire();
  void release();

 private:
  uint32_t slot_ = UINT32_MAX;
  uint32_t second_slot_ = UINT32_MAX;
  uint32_t context_slot_ = UINT32_MAX;
  Use use_ = Use::kNone;
  Use second_use_ = Use::kNone;
  Use context_use_ = Use::kNone;
  uint8_t pools_ = 0;
  void* object_ = nullptr;
  void* second_object_ = nullptr;
  ssm_context* context_ = nullptr;
};

// Resolves a context handle without leasing it, for ssm_last_error: nullptr unless live.
ssm_context* peek_context(const void* handle);

}  // namespace ssm::abi
