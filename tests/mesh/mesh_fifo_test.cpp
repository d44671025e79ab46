// The OpenMesh path opens an OFF file by name a second time (OFFReader::can_u_read primes the
// reader's flags from the header): should the path have become a FIFO since the bytes were read,
// that open must not block. A blocked call is released after a deadline by opening the FIFO's
// other end, so a regression fails instead of hanging.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <string>

#include "core/diagnostics.h"
#include "mesh/mesh_test_support.h"
#include "mesh/openmesh_io.h"

namespace ssm {
namespace {

TEST(MeshFifo, OpenMeshOffPathRefusesAFifoInsteadOfOpeningIt) {
  const std::string dir = test::scratch_dir("MeshFifo.OpenMeshOffPathRefusesAFifo");
  const std::string fifo = dir + "/tetra.off";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string bytes =
      "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  OpenMeshReadRequest request;
  request.format = MeshFormat::kOff;
  request.data_offset = 10;
  request.declared_vertices = 4;
  Diagnostics diag;
  PolygonSoup soup;
  auto result = std::async(
      std::launch::async, [&] { return openmesh_read(fifo.c_str(), bytes, request, &soup, diag); });
  if (result.wait_for(std::chrono::seconds(10)) != std::future_status::ready) {
    ADD_FAILURE() << "openmesh_read blocked on the FIFO";
    const int writer = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
    (void)result.get();
    if (writer >= 0) ::close(writer);
    return;
  }
  EXPECT_EQ(result.get(), Status::kIo);
  EXPECT_NE(std::string(diag.message()).find("tetra.off is a FIFO, not a regular file"),
            std::string::npos)
      << diag.message();
}

}  // namespace
}  // namespace ssm
