// ssm_context: lives at the start of the caller's block; the rest of the block is its arena.
#include <new>

#include "abi/abi_handles.h"
#include "abi/abi_internal.h"
#include "core/raw_enum.h"

namespace {

using ssm::Status;
using ssm::abi::fail;
using ssm::abi::Kind;
using ssm::abi::Lease;
using ssm::abi::Use;

constexpr size_t kDefaultArenaBytes = size_t{64} << 20;
// The largest arena accepted: keeps every size computation far from overflow.
constexpr size_t kMaxArenaBytes = SIZE_MAX / 4;
// Slack so that any block alignment works: the context header and the arena start are aligned.
constexpr size_t kAlignmentSlack = 2 * alignof(std::max_align_t) + 64;

ssm_status resolve_options(const ssm_context_options* given, const char* function,
                           ssm_context_options* out) {
  (void)ssm_context_options_default(out);
  if (given == nullptr) {
    return SSM_OK;
  }
  const ssm_status status =
      ssm::abi::read_options(nullptr, given, sizeof(ssm_context_options), function, out);
  if (status != SSM_OK) {
    return status;
  }
  if (out->arena_bytes > kMaxArenaBytes) {
    return fail(nullptr, Status::kInvalidArgument,
                "%s: arena_bytes %zu is larger than the maximum %zu", function, out->arena_bytes,
                kMaxArenaBytes);
  }
  const long long level = ssm::raw_enum_value(out->log_level);
  if (level < SSM_LOG_DEBUG || level > SSM_LOG_OFF) {
    return fail(nullptr, Status::kInvalidArgument, "%s: log_level %lld is not an ssm_log_level",
                function, level);
  }
  return SSM_OK;
}

// The core logs through LogSink; this adapts it to the C callback type without a cast of
// function-pointer types.
void forward_log(void* user, ssm::LogLevel level, const char* message) {
  const auto* context = static_cast<const ssm_context*>(user);
  context->log_callback(context->log_user, static_cast<ssm_log_level>(level), message);
}

void install_log(ssm_context* context, ssm_log_fn callback, void* user, ssm_log_level level) {
  context->log_callback = callback;
  context->log_user = user;
  context->log.function = callback != nullptr ? forward_log : nullptr;
  context->log.user = context;
  context->log.min_level = static_cast<ssm::LogLevel>(level);
}

size_t required_bytes(const ssm_context_options& options) {
  return sizeof(ssm_context) + kAlignmentSlack + options.arena_bytes;
}

}  // namespace

extern "C" {

SSM_API ssm_status ssm_context_options_default(ssm_context_options* options) {
  if (options == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_context_options_default: options is NULL");
  }
  options->struct_size = sizeof(ssm_context_options);
  options->arena_bytes = kDefaultArenaBytes;
  options->log_callback = nullptr;
  options->log_user = nullptr;
  options->log_level = SSM_LOG_WARNING;
  options->thread_count = 0;
  return SSM_OK;
}

SSM_API ssm_status ssm_context_memory_required(const ssm_context_options* options,
                                               size_t* out_bytes) {
  if (out_bytes == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_context_memory_required: out_bytes is NULL");
  }
  *out_bytes = 0;
  ssm_context_options resolved;
  const ssm_status status = resolve_options(options, "ssm_context_memory_required", &resolved);
  if (status != SSM_OK) {
    return status;
  }
  *out_bytes = required_bytes(resolved);
  return SSM_OK;
}

SSM_API ssm_status ssm_context_create(void* memory, size_t memory_size,
                                      const ssm_context_options* options,
                                      ssm_context** out_context) {
  if (out_context == nullptr) {
    return fail(nullptr, Status::kNullArgument, "ssm_context_create: out_context is NULL");
  }
  *out_context = nullptr;
  if (memory == nullptr) {
    return fail(nullptr, Status::kNullArgument,
                "ssm_context_create: memory block is NULL (allocate "
                "ssm_context_memory_required() bytes and pass them)");
  }
  ssm_context_options resolved;
  const ssm_status status = resolve_options(options, "ssm_context_create", &resolved);
  if (status != SSM_OK) {
    return status;
  }
  const size_t required = required_bytes(resolved);
  if (memory_size < required) {
    return fail(nullptr, Status::kBufferTooSmall,
                "ssm_context_create: memory block of %zu bytes is smaller than the %zu bytes "
                "required for an arena of %zu bytes (see ssm_context_memory_required)",
                memory_size, required, resolved.arena_bytes);
  }

  // Place the context header at the first aligned address, the arena right after it.
  ssm::Arena block(memory, memory_size);
  void* header = block.allocate(sizeof(ssm_context), alignof(ssm_context));
  void* arena_start = block.allocate(resolved.arena_bytes, alignof(std::max_align_t));
  if (header == nullptr || arena_start == nullptr) {
    return fail(nullptr, Status::kOutOfMemory,
                "ssm_context_create: the memory block of %zu bytes cannot hold the context "
                "header and its %zu-byte arena",
                memory_size, resolved.arena_bytes);
  }
  if (ssm::abi::is_live_object(header)) {
    // Its handles would otherwise act on the new context.
    return fail(nullptr, Status::kInvalidArgument,
                "ssm_context_create: the memory block holds a live context (destroy it with "
                "ssm_context_destroy first)");
  }
  auto* context = new (header) ssm_context;
  context->block = memory;
  context->block_bytes = memory_size;
  new (&context->arena) ssm::Arena(arena_start, resolved.arena_bytes);
  context->error.clear();
  install_log(context, resolved.log_callback, resolved.log_user, resolved.log_level);
  context->thread_count = resolved.thread_count;
  context->scenes = nullptr;
  void* handle = ssm::abi::register_handle(Kind::kContext, context, nullptr);
  if (handle == nullptr) {
    context->~ssm_context();
    return fail(nullptr, Status::kOutOfMemory,
                "ssm_context_create: the handle table is full (%zu contexts, models and scenes "
                "are open; destroy some)",
                ssm::abi::kHandleSlots);
  }
  context->handle = handle;
  context->magic = ssm_context::kAliveMagic;
  context->log.log(ssm::LogLevel::kDebug, "ssm_context_create: %zu-byte block, %zu-byte arena",
                   memory_size, resolved.arena_bytes);
  ssm::abi::thread_error().clear();
  *out_context = static_cast<ssm_context*>(handle);
  return SSM_OK;
}

SSM_API ssm_status ssm_context_destroy(ssm_context* handle) {
  Lease lease;  // exclusive: refused (BUSY) while any call on the context or its objects runs
  const ssm_status status = lease.take(handle, Kind::kContext, Use::kExclusive, Use::kNone,
                                       ssm::abi::kNoPool, "ssm_context_destroy", "context");
  if (status != SSM_OK) {
    return status;
  }
  ssm_context* context = lease.context();
  context->log.log(ssm::LogLevel::kDebug, "ssm_context_destroy: arena high-water %zu bytes",
                   context->arena.high_water());
  ssm::abi::destroy_all_scenes(context);
  lease.retire();  // and every model and scene handle of the context
  context->magic = ssm_context::kDeadMagic;
  context->~ssm_context();  // stops the query device's threads; the block stays the caller's
  return SSM_OK;
}

SSM_API ssm_status ssm_clear_error(ssm_context* handle) {
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kContext, Use::kExclusive, Use::kNone,
                                       ssm::abi::kNoPool, "ssm_clear_error", "context");
  if (status != SSM_OK) {
    return status;
  }
  ssm_context* context = lease.context();
  context->error.clear();
  return SSM_OK;
}

SSM_API ssm_status ssm_context_memory_usage(const ssm_context* handle,
                                            ssm_memory_usage* out_usage) {
  Lease lease;
  const ssm_status status = lease.take(handle, Kind::kContext, Use::kShared, Use::kNone,
                                       ssm::abi::kNoPool, "ssm_context_memory_usage", "context");
  if (status != SSM_OK) {
    return status;
  }
  const ssm_context* context = lease.context();
  if (out_usage == nullptr) {
    return fail(context, Status::kNullArgument, "ssm_context_memory_usage: out_usage is NULL");
  }
  const ssm_status size =
      ssm::abi::check_output_size(context, out_usage, "ssm_context_memory_usage", "out_usage");
  if (size != SSM_OK) {
    return size;
  }
  ssm_memory_usage usage;
  ssm::abi::clear_output(&usage);  // padding too: no stack bytes reach the caller
  usage.block_bytes = context->block_bytes;
  usage.arena_capacity = context->arena.capacity();
  usage.arena_used = context->arena.used();
  usage.arena_high_water = context->arena.high_water();
  ssm::abi::write_output(out_usage, usage);
  return SSM_OK;
}

SSM_API ssm_status ssm_context_set_log_callback(ssm_context* handle, ssm_log_fn callback,
                                                void* user, ssm_log_level level) {
  Lease lease;
  const ssm_status status =
      lease.take(handle, Kind::kContext, Use::kExclusive, Use::kNone, ssm::abi::kNoPool,
                 "ssm_context_set_log_callback", "context");
  if (status != SSM_OK) {
    return status;
  }
  ssm_context* context = lease.context();
  // The level arrives by value: an int parameter would be cleaner, but the C type is the enum.
  const long long raw_level = ssm::raw_enum_value(level);
  if (raw_level < SSM_LOG_DEBUG || raw_level > SSM_LOG_OFF) {
    return fail(context, Status::kInvalidArgument,
                "ssm_context_set_log_callback: level %lld is not an ssm_log_level", raw_level);
  }
  install_log(context, callback, user, level);
  return SSM_OK;
}

}  // extern "C"
