// STL (binary and ascii) into a polygon soup, without OpenMesh: OpenMesh's STL reader merges
// points closer than FLT_MIN through a map whose comparison is not an ordering, so which tiny
// coordinates merge depends on the facets read before - even on facets it then drops - and a
// mesh written back could read as another. Here equal points (bit for bit, with -0 = +0) are
// one vertex, numbered in first-seen order, and a facet whose corners collapse is dropped.
#pragma once

#include <string_view>

#include "core/diagnostics.h"
#include "core/status.h"
#include "mesh/openmesh_io.h"

namespace ssm {

// `bytes`: the whole file, already checked by the preflight (binary: 84 + 50 n bytes; ascii:
// its facet structure and numbers). Errors: kMalformed (a coordinate that does not parse),
// kOutOfMemory.
[[nodiscard]] Status read_stl_soup(const char* path, std::string_view bytes, bool binary,
                                   PolygonSoup* out, Diagnostics& diag);

}  // namespace ssm
