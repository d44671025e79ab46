// Input files that are not regular files: a FIFO must be refused at once with a message that
// says what it is, by every reader of the kernel (whole-file read, mesh reader incl. the OpenMesh
// path, model reader). A reader that blocks is released after a deadline by opening the FIFO's
// other end, so a regression fails instead of hanging the suite.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <future>
#include <string>
#include <vector>

#include "core/diagnostics.h"
#include "core/file_io.h"
#include "mesh/mesh_io.h"
#include "mesh/mesh_test_support.h"
#include "model/model_file.h"

namespace ssm {
namespace {

std::string make_fifo(const std::string& dir, const std::string& name) {
  const std::string path = dir + "/" + name;
  EXPECT_EQ(::mkfifo(path.c_str(), 0600), 0) << path;
  return path;
}

// Runs `read` (which must return without blocking); if it is still running after 10 s, the
// FIFO gets a writer so that the read returns, and the test fails.
Status run_with_deadline(const std::string& fifo, const std::function<Status()>& read) {
  auto result = std::async(std::launch::async, read);
  if (result.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    ADD_FAILURE() << "reading " << fifo << " blocked";
    const int writer = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    const Status status = result.get();
    if (writer >= 0) ::close(writer);
    return status;
  }
  return result.get();
}

TEST(FileIo, ReadWholeFileRefusesAFifoWithoutBlocking) {
  const std::string dir = test::scratch_dir("FileIo.ReadWholeFileRefusesAFifoWithoutBlocking");
  const std::string fifo = make_fifo(dir, "input.bin");
  Diagnostics diag;
  std::string bytes = "old";
  const Status status =
      run_with_deadline(fifo, [&] { return read_whole_file(fifo.c_str(), &bytes, diag); });
  EXPECT_EQ(status, Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("input.bin is a FIFO, not a regular file"),
            std::string::npos)
      << diag.message();
  EXPECT_TRUE(bytes.empty());
}

TEST(FileIo, OpenAndCheckRegularFileNameWhatTheFileIs) {
  const std::string dir = test::scratch_dir("FileIo.OpenAndCheckRegularFileNameWhatTheFileIs");
  const std::string fifo = make_fifo(dir, "pipe");
  Diagnostics diag;
  int fd = 123;
  EXPECT_EQ(run_with_deadline(fifo, [&] { return open_regular_file(fifo.c_str(), &fd, diag); }),
            Status::kIo);
  EXPECT_EQ(fd, -1);
  EXPECT_NE(std::string(diag.message()).find("pipe is a FIFO, not a regular file"),
            std::string::npos)
      << diag.message();
  Diagnostics check;
  EXPECT_EQ(check_regular_file(fifo.c_str(), check), Status::kIo);
  EXPECT_NE(std::string(check.message()).find("is a FIFO"), std::string::npos);
  Diagnostics directory;
  EXPECT_EQ(check_regular_file(dir.c_str(), directory), Status::kIo);
  EXPECT_NE(std::string(directory.message()).find("is a directory, not a regular file"),
            std::string::npos)
      << directory.message();
  Diagnostics device;
  EXPECT_EQ(open_regular_file("/dev/null", &fd, device), Status::kIo);
  EXPECT_NE(std::string(device.message()).find("/dev/null is a character device"),
            std::string::npos)
      << device.message();

  // A regular file opens, and the descriptor is blocking again.
  const std::string file = dir + "/plain.txt";
  test::write_bytes(file, "abc");
  Diagnostics ok;
  ASSERT_EQ(open_regular_file(file.c_str(), &fd, ok), Status::kOk) << ok.message();
  EXPECT_EQ(::fcntl(fd, F_GETFL) & O_NONBLOCK, 0);
  ::close(fd);
  EXPECT_EQ(check_regular_file(file.c_str(), ok), Status::kOk);
}

TEST(FileIo, EveryMeshFormatRefusesAFifo) {
  const std::string dir = test::scratch_dir("FileIo.EveryMeshFormatRefusesAFifo");
  for (const char* name : {"f.off", "f.ply", "f.obj", "f.stl"}) {
    SCOPED_TRACE(name);
    const std::string fifo = make_fifo(dir, name);
    Diagnostics diag;
    TriangleMesh mesh;
    const Status status =
        run_with_deadline(fifo, [&] { return read_mesh(fifo.c_str(), &mesh, diag); });
    EXPECT_EQ(status, Status::kIo);
    EXPECT_NE(std::string(diag.message()).find(std::string(name) + " is a FIFO"), std::string::npos)
        << diag.message();
  }
}

TEST(FileIo, ModelReaderRefusesAFifo) {
  const std::string dir = test::scratch_dir("FileIo.ModelReaderRefusesAFifo");
  const std::string fifo = make_fifo(dir, "model.ssm");
  Diagnostics diag;
  std::vector<std::byte> bytes;
  const Status status =
      run_with_deadline(fifo, [&] { return model::read_file_bytes(fifo, &bytes, diag); });
  EXPECT_EQ(status, Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("model.ssm is a FIFO, not a regular file"),
            std::string::npos)
      << diag.message();
}

}  // namespace
}  // namespace ssm
