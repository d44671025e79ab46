// libFuzzer target: the cell-complex JSON (src/correspond/cell_complex.h). What parses must pass
// validate_complex, and must round-trip: complex_json -> parse gives the same complex (compared
// as its JSON text).
#include <string>
#include <string_view>

#include "core/diagnostics.h"
#include "correspond/cell_complex.h"
#include "fuzz_support.h"

namespace k = ssm::correspond;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  k::CellComplex complex;
  ssm::Diagnostics diag;
  if (k::parse_complex_json(text, &complex, diag) != ssm::Status::kOk) {
    FUZZ_CHECK(diag.message()[0] != '\0');
    return 0;
  }
  FUZZ_CHECK(k::validate_complex(complex, diag) == ssm::Status::kOk);
  for (const k::ComplexEdge& e : complex.edges) {
    FUZZ_CHECK(e.a < complex.vertices.size() && e.b < complex.vertices.size());
    for (uint32_t v : e.via) FUZZ_CHECK(v < complex.vertices.size());
  }
  for (const k::ComplexCell& c : complex.cells) {
    FUZZ_CHECK(!c.edges.empty());
    for (int32_t id : c.edges) {
      FUZZ_CHECK(id != 0 &&
                 static_cast<size_t>(id > 0 ? id : -int64_t{id}) <= complex.edges.size());
    }
  }
  const std::string json = k::complex_json(complex);
  k::CellComplex again;
  if (k::parse_complex_json(json, &again, diag) != ssm::Status::kOk) {
    std::fprintf(stderr, "re-parse: %s\n", diag.message());
    FUZZ_CHECK(!"complex_json output parses");
  }
  FUZZ_CHECK(k::complex_json(again) == json);
  FUZZ_CHECK(again.vertices == complex.vertices);
  return 0;
}
