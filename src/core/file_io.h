// Whole-file read and atomic whole-file write, with messages that name the path and the OS
// error. Used by the mesh and model writers; POSIX.
#pragma once

#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

// Reads the regular file `path` into `bytes`. kIo (missing, unreadable, a directory).
Status read_whole_file(const char* path, std::string* bytes, Diagnostics& diag);

// Writes `bytes` to `path` atomically: a temporary ".<name>.tmp.XXXXXX" in the same directory
// (mkstemp), fsync, rename over `path`, then fsync of the directory. On failure the temporary
// file is removed and an existing `path` is untouched. A new file gets mode 0644, a replaced
// file keeps its mode. kIo on any failure.
Status write_file_atomically(const char* path, std::string_view bytes, Diagnostics& diag);

}  // namespace ssm
