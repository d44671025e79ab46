// Whole-file read and atomic whole-file write, with messages that name the path and the OS
// error. Used by the mesh and model writers; POSIX.
#pragma once

#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"

namespace ssm {

// Opens `path` read-only without blocking on what is not a regular file: O_NONBLOCK for the
// open (a FIFO would otherwise wait for a writer forever), fstat() of the open descriptor (no
// race between check and use), then O_NONBLOCK cleared. *fd is the descriptor (close-on-exec;
// the caller closes it). kIo "PATH is a FIFO, not a regular file", "PATH: cannot open: ...".
Status open_regular_file(const char* path, int* fd, Diagnostics& diag);

// For a path that a library opens by itself: kIo unless `path` names a regular file now
// (stat() follows links; nothing is opened, so a FIFO does not block). Same messages.
Status check_regular_file(const char* path, Diagnostics& diag);

// Reads the regular file `path` into `bytes` (opened with open_regular_file). kIo (missing,
// unreadable, a directory, a FIFO or device).
Status read_whole_file(const char* path, std::string* bytes, Diagnostics& diag);

// Writes `bytes` to `path` atomically: a temporary ".<name>.tmp.XXXXXX" in the same directory
// (mkstemp), fsync, rename over `path`, then fsync of the directory. On failure the temporary
// file is removed and an existing `path` is untouched. A new file gets mode 0644, a replaced
// file keeps its mode. kIo on any failure.
Status write_file_atomically(const char* path, std::string_view bytes, Diagnostics& diag);

}  // namespace ssm
