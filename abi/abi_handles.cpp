// The handle table (abi_handles.h): static memory, one mutex, no allocation.
#include "abi/abi_handles.h"

#include <mutex>

#include "abi/abi_internal.h"
#include "core/arena.h"

namespace ssm::abi {
namespace {

static_assert(sizeof(uintptr_t) == 8, "handles encode a 50-bit generation in a 64-bit pointer");

constexpr unsigned kSlotBits = 12;
constexpr unsigned kKindBits = 2;
static_assert(kHandleSlots == size_t{1} << kSlotBits);
constexpr uint32_t kNoSlot = UINT32_MAX;

enum class Retired : uint8_t { kNever = 0, kClosed = 1, kContextDestroyed = 2 };

struct Slot {
  uint64_t generation = 0;  // 0: free
  Kind kind = Kind::kNone;
  void* object = nullptr;
  uint32_t owner = kNoSlot;  // the context's slot (models, scenes)
  int32_t users = 0;         // -1: one exclusive lease; n > 0: n shared leases
  uint8_t pools = 0;         // context slots: the worker pools leased
  // The last handle retired here, so that its next use says why it is invalid.
  uint64_t retired_generation = 0;
  Retired retired_how = Retired::kNever;
};

Slot g_slots[kHandleSlots];
std::mutex g_mutex;
uint64_t g_generation = 0;  // the last generation given out
uint32_t g_cursor = 0;      // next slot to try: slots are re-used as late as possible

const char* type_name(Kind kind) {
  switch (kind) {
    case Kind::kContext: return "ssm_context";
    case Kind::kModel: return "ssm_model";
    case Kind::kScene: return "ssm_scene";
    case Kind::kNone: break;
  }
  return "handle";
}

const char* creator(Kind kind) {
  switch (kind) {
    case Kind::kContext: return "ssm_context_create";
    case Kind::kModel: return "ssm_model_open";
    case Kind::kScene: return "ssm_scene_create";
    case Kind::kNone: break;
  }
  return "?";
}

const char* closer(Kind kind) {
  switch (kind) {
    case Kind::kContext: return "ssm_context_destroy";
    case Kind::kModel: return "ssm_model_close";
    case Kind::kScene: return "ssm_scene_destroy";
    case Kind::kNone: break;
  }
  return "?";
}

uintptr_t encode(uint32_t slot, Kind kind, uint64_t generation) {
  return static_cast<uintptr_t>((generation << (kSlotBits + kKindBits)) |
                                (uint64_t{static_cast<uint8_t>(kind)} << kSlotBits) | slot);
}

// Finds the live slot of `handle` (kind checked) or records why there is none. Caller holds
// g_mutex.
ssm_status find(const void* handle, Kind kind, const char* function, const char* name,
                uint32_t* out_slot) {
  if (handle == nullptr) {
    return fail(nullptr, Status::kNullArgument, "%s: %s is NULL", function, name);
  }
  const auto value = reinterpret_cast<uintptr_t>(handle);
  const auto slot = static_cast<uint32_t>(value & (kHandleSlots - 1));
  const auto handle_kind = static_cast<Kind>((value >> kSlotBits) & 3u);
  const uint64_t generation = value >> (kSlotBits + kKindBits);
  if (handle_kind != kind || generation == 0 || generation > g_generation) {
    return fail(nullptr, Status::kInvalidHandle, "%s: %s is not an %s created by %s", function,
                name, type_name(kind), creator(kind));
  }
  const Slot& s = g_slots[slot];
  if (s.generation == generation && s.kind == kind) {
    *out_slot = slot;
    return SSM_OK;
  }
  if (s.retired_generation == generation) {
    if (s.retired_how == Retired::kContextDestroyed) {
      return fail(nullptr, Status::kInvalidHandle,
                  "%s: %s's context was destroyed (use after ssm_context_destroy)", function, name);
    }
    return fail(nullptr, Status::kInvalidHandle, "%s: %s was %s (use after %s)", function, name,
                kind == Kind::kModel ? "closed" : "destroyed", closer(kind));
  }
  return fail(nullptr, Status::kInvalidHandle,
              "%s: %s is stale: that %s was %s (or its context destroyed) and its slot has been "
              "re-used since",
              function, name, type_name(kind), kind == Kind::kModel ? "closed" : "destroyed");
}

// Whether `use` can be added to a slot's current leases.
bool free_for(const Slot& s, Use use) {
  switch (use) {
    case Use::kNone: return true;
    case Use::kShared: return s.users >= 0;
    case Use::kExclusive: return s.users == 0;
  }
  return false;
}

void add_use(Slot& s, Use use) {
  if (use == Use::kShared) ++s.users;
  if (use == Use::kExclusive) s.users = -1;
}

void drop_use(Slot& s, Use use) {
  if (use == Use::kShared && s.users > 0) --s.users;
  if (use == Use::kExclusive && s.users < 0) s.users = 0;
}

void retire_slot(uint32_t slot, Retired how) {
  Slot& s = g_slots[slot];
  s.retired_generation = s.generation;
  s.retired_how = how;
  s.generation = 0;
  s.kind = Kind::kNone;
  s.object = nullptr;
  s.owner = kNoSlot;
  s.users = 0;
  s.pools = 0;
}

ssm_status busy(const char* function, const char* what, const char* name) {
  return fail(nullptr, Status::kBusy,
              "%s: %s%s is in use by another call (another thread); calls on one ssmkit object "
              "must not overlap",
              function, what, name);
}

}  // namespace

void* register_handle(Kind kind, void* object, const void* owner) {
  if (ssm::fault::fail_now()) {
    return nullptr;  // the allocation-failure sweep: as if the table were full
  }
  std::lock_guard<std::mutex> lock(g_mutex);
  uint32_t owner_slot = kNoSlot;
  if (owner != nullptr) {
    const auto value = reinterpret_cast<uintptr_t>(owner);
    owner_slot = static_cast<uint32_t>(value & (kHandleSlots - 1));
  }
  for (size_t tried = 0; tried < kHandleSlots; ++tried) {
    const uint32_t slot = g_cursor;
    g_cursor = static_cast<uint32_t>((g_cursor + 1) % kHandleSlots);
    Slot& s = g_slots[slot];
    if (s.generation != 0) {
      continue;
    }
    s.generation = ++g_generation;
    s.retired_generation = 0;  // older handles of this slot are now merely stale
    s.retired_how = Retired::kNever;
    s.kind = kind;
    s.object = object;
    s.owner = owner_slot;
    s.users = 0;
    s.pools = 0;
    return reinterpret_cast<void*>(encode(slot, kind, s.generation));
  }
  return nullptr;
}

bool is_live_object(const void* object) {
  std::lock_guard<std::mutex> lock(g_mutex);
  for (const Slot& s : g_slots) {
    if (s.generation != 0 && s.object == object) return true;
  }
  return false;
}

ssm_context* peek_context(const void* handle) {
  if (handle == nullptr) return nullptr;
  std::lock_guard<std::mutex> lock(g_mutex);
  const auto value = reinterpret_cast<uintptr_t>(handle);
  const auto slot = static_cast<uint32_t>(value & (kHandleSlots - 1));
  const Slot& s = g_slots[slot];
  if (s.kind != Kind::kContext || s.generation == 0 ||
      encode(slot, Kind::kContext, s.generation) != value) {
    return nullptr;
  }
  return static_cast<ssm_context*>(s.object);
}

ssm_status Lease::take(const void* handle, Kind kind, Use use, Use context_use, uint8_t pools,
                       const char* function, const char* name) {
  release();
  std::lock_guard<std::mutex> lock(g_mutex);
  uint32_t slot = kNoSlot;
  const ssm_status found = find(handle, kind, function, name, &slot);
  if (found != SSM_OK) {
    return found;
  }
  Slot& s = g_slots[slot];
  uint32_t context_slot = kind == Kind::kContext ? slot : s.owner;
  Slot& c = g_slots[context_slot];
  if (!free_for(s, use)) {
    return busy(function, "", name);
  }
  if (kind != Kind::kContext && !free_for(c, context_use)) {
    return busy(function, "the context of ", name);
  }
  if ((c.pools & pools) != 0) {
    return busy(function,
                pools == kFitPool ? "the surface-fit worker pool of the context of "
                                  : "the query worker pool of the context of ",
                name);
  }
  add_use(s, use);
  if (kind != Kind::kContext) {
    add_use(c, context_use);
  } else {
    context_use = Use::kNone;
  }
  c.pools |= pools;
  slot_ = slot;
  use_ = use;
  context_slot_ = context_slot;
  context_use_ = context_use;
  pools_ = pools;
  object_ = s.object;
  context_ = static_cast<ssm_context*>(c.object);
  return SSM_OK;
}

ssm_status Lease::take_second(const void* handle, Use use, const char* function, const char* name) {
  std::lock_guard<std::mutex> lock(g_mutex);
  const Kind kind = g_slots[slot_].kind;
  uint32_t slot = kNoSlot;
  const ssm_status found = find(handle, kind, function, name, &slot);
  if (found != SSM_OK) {
    return found;
  }
  Slot& s = g_slots[slot];
  if (s.owner != context_slot_) {
    return fail(nullptr, Status::kInvalidArgument, "%s: the scenes belong to different contexts",
                function);
  }
  if (slot == slot_) {
    second_object_ = s.object;  // the same object twice: held once
    return SSM_OK;
  }
  if (!free_for(s, use)) {
    return busy(function, "", name);
  }
  add_use(s, use);
  second_slot_ = slot;
  second_use_ = use;
  second_object_ = s.object;
  return SSM_OK;
}

void Lease::retire() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (slot_ == kNoSlot) return;
  const Slot& s = g_slots[slot_];
  if (s.kind == Kind::kContext) {
    for (uint32_t other = 0; other < kHandleSlots; ++other) {
      if (other != slot_ && g_slots[other].generation != 0 && g_slots[other].owner == slot_) {
        retire_slot(other, Retired::kContextDestroyed);
      }
    }
  } else if (context_slot_ != kNoSlot) {
    drop_use(g_slots[context_slot_], context_use_);
    g_slots[context_slot_].pools &= static_cast<uint8_t>(~pools_);
  }
  retire_slot(slot_, Retired::kClosed);
  slot_ = second_slot_ = context_slot_ = kNoSlot;
  use_ = second_use_ = context_use_ = Use::kNone;
  pools_ = 0;
}

void Lease::release() {
  if (slot_ == kNoSlot) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  drop_use(g_slots[slot_], use_);
  if (second_slot_ != kNoSlot) drop_use(g_slots[second_slot_], second_use_);
  if (context_slot_ != kNoSlot) {
    if (context_slot_ != slot_) drop_use(g_slots[context_slot_], context_use_);
    g_slots[context_slot_].pools &= static_cast<uint8_t>(~pools_);
  }
  slot_ = second_slot_ = context_slot_ = kNoSlot;
  use_ = second_use_ = context_use_ = Use::kNone;
  pools_ = 0;
}

}  // namespace ssm::abi
