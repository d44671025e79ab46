// libFuzzer target: the shape-list file of `ssmkit build` / `quality` (tools/ssmkit/shape_list.h)
// and the count lists of `--modes` (parse_count_list). An input whose first byte is 'C' is a
// count list (the rest, as text); any other input is a list file, written to a scratch directory
// that holds three small meshes (a.off and b.off share a tetrahedron's topology, c.off is a
// square). Inputs with a '/' are skipped so that no list entry can name a file outside that
// directory (a FIFO there would block).
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "shape_list.h"

namespace {

const char kTetrahedron[] =
    "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n"
    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
const char kTetrahedron2[] =
    "OFF\n4 4 0\n0 0 0\n2 0 0\n0 2 0\n0 0 2\n"
    "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
const char kSquare[] = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";

void write_meshes() {
  static bool done = false;
  if (done) return;
  done = true;
  for (auto [name, text] : {std::pair{"a.off", kTetrahedron}, std::pair{"b.off", kTetrahedron2},
                            std::pair{"c.off", kSquare}}) {
    ssm_fuzz::write_scratch_file(name, reinterpret_cast<const uint8_t*>(text), std::strlen(text));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 0 && data[0] == 'C') {
    const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
    std::vector<size_t> counts;
    if (ssmkit::parse_count_list("fuzz", "--modes", text.c_str(), &counts)) {
      FUZZ_CHECK(!counts.empty());
      for (size_t i = 0; i < counts.size(); ++i) {
        FUZZ_CHECK(counts[i] >= 1 && counts[i] <= 100000);
        FUZZ_CHECK(i == 0 || counts[i] > counts[i - 1]);
      }
    }
    return 0;
  }
  if (std::memchr(data, '/', size) != nullptr) return 0;
  write_meshes();
  const std::string list = ssm_fuzz::write_scratch_file("shapes.txt", data, size);
  ssmkit::ShapeSet set;
  if (!ssmkit::load_shape_list("fuzz", list.c_str(), &set)) return 0;
  FUZZ_CHECK(set.shapes.size() >= 2);
  FUZZ_CHECK(set.paths.size() == set.shapes.size());
  for (const auto& shape : set.shapes) {
    FUZZ_CHECK(shape.cols() == set.shapes[0].cols());
    FUZZ_CHECK(shape.allFinite());
  }
  for (uint32_t i : set.triangles) FUZZ_CHECK(i < static_cast<size_t>(set.shapes[0].cols()));
  return 0;
}
