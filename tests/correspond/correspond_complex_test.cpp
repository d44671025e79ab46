// The cell-complex JSON format and its validation.
#include <gtest/gtest.h>

#include <string>

#include "correspond/cell_complex.h"

namespace ssm::correspond {
namespace {

const char* kSquare = R"({
  "format": "ssmkit-cell-complex", "format_version": 1,
  "vertices": ["a", "b", "c", "d"],
  "edges": [
    {"name": "ab", "from": "a", "to": "b"},
    {"name": "bc", "from": "b", "to": "c", "boundary": true},
    {"name": "cd", "from": "c", "to": "d", "via": ["a"]},
    {"from": "d", "to": "a"}
  ],
  "cells": [
    {"name": "inside", "edges": ["ab", "bc", 3, 4]},
    {"name": "other", "edges": [-4, "-cd", -1]}
  ]
})";

TEST(CorrespondComplex, ParsesNamesIdsAndFlags) {
  CellComplex k;
  Diagnostics diag;
  // "cd" via "a" is fine for parsing; "other" does not close (d -> c then a -> b ends at a...).
  ASSERT_NE(parse_complex_json(kSquare, &k, diag), Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("cell 'other'"), std::string::npos) << diag.message();
  std::string fixed = kSquare;
  fixed.replace(fixed.find("[-4, \"-cd\", -1]"), std::string("[-4, \"-cd\", -1]").size(),
                "[-4, \"-cd\", 5, -1]");
  fixed.replace(
      fixed.find("{\"from\": \"d\", \"to\": \"a\"}"),
      std::string("{\"from\": \"d\", \"to\": \"a\"}").size(),
      "{\"from\": \"d\", \"to\": \"a\"}, {\"name\": \"cb\", \"from\": \"c\", \"to\": \"b\"}");
  // other: a -> d (-4), d -> c (-cd), c -> b (5), b -> a (-1).
  ASSERT_EQ(parse_complex_json(fixed, &k, diag), Status::kOk) << diag.message();
  ASSERT_EQ(k.vertices.size(), 4u);
  ASSERT_EQ(k.edges.size(), 5u);
  EXPECT_TRUE(k.edges[1].boundary);
  ASSERT_EQ(k.edges[2].via.size(), 1u);
  EXPECT_EQ(k.edges[2].via[0], 0u);
  EXPECT_EQ(k.cells[0].edges, (std::vector<int32_t>{1, 2, 3, 4}));
  EXPECT_EQ(k.cells[1].edges, (std::vector<int32_t>{-4, -3, 5, -1}));
  // Round trip.
  CellComplex again;
  ASSERT_EQ(parse_complex_json(complex_json(k), &again, diag), Status::kOk)
      << diag.message() << complex_json(k);
  EXPECT_EQ(again.vertices, k.vertices);
  ASSERT_EQ(again.edges.size(), k.edges.size());
  for (size_t e = 0; e < k.edges.size(); ++e) {
    EXPECT_EQ(again.edges[e].a, k.edges[e].a);
    EXPECT_EQ(again.edges[e].b, k.edges[e].b);
    EXPECT_EQ(again.edges[e].boundary, k.edges[e].boundary);
    EXPECT_EQ(again.edges[e].via, k.edges[e].via);
  }
  EXPECT_EQ(again.cells[1].edges, k.cells[1].edges);
}

struct BadCase {
  const char* text;
  Status code;
  const char* needle;
};

TEST(CorrespondComplex, MalformedAndInvalidInputIsNamed) {
  const BadCase cases[] = {
      {"", Status::kMalformed, "byte 0"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\",]}", Status::kMalformed,
       "expected a value"},
      {"[1, 2]", Status::kMalformed, "must be an object"},
      {"{\"format\": \"other\"}", Status::kMalformed, "format"},
      {"{\"format\": \"ssmkit-cell-complex\", \"format_version\": 2}", Status::kVersionMismatch,
       "format_version"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"zz\"}], \"cells\": []}",
       Status::kMalformed, "unknown vertex 'zz'"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\"}], \"cells\": [{\"name\": \"c\", \"edges\": [1, 7]}]}",
       Status::kInvalidArgument, "edge id 7 out of range"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\"}], \"cells\": [{\"name\": \"c\", \"edges\": [1, 1]}]}",
       Status::kInvalidArgument, "cell 'c': the cycle does not close"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\"}, {\"from\": \"b\", \"to\": \"a\"}], \"cells\": [{\"name\": \"c\", \"edges\": [1, "
       "2]}, {\"name\": \"d\", "
       "\"edges\": [1, 2]}]}",
       Status::kInvalidArgument, "twice the same way round"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"a\"], \"edges\": [], "
       "\"cells\": []}",
       Status::kInvalidArgument, "needs vertices, edges and cells"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\", \"boundary\": true}, {\"from\": \"b\", \"to\": \"a\"}], \"cells\": [{\"name\": "
       "\"c\", \"edges\": [1, "
       "2]}, {\"name\": \"d\", \"edges\": [-2, -1]}]}",
       Status::kInvalidArgument, "boundary edge 1"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\", \"x\"], \"edges\": "
       "[{\"from\": \"a\", "
       "\"to\": \"b\"}, {\"from\": \"b\", \"to\": \"a\"}, {\"from\": \"a\", \"to\": \"x\"}], "
       "\"cells\": [{\"name\": "
       "\"c\", \"edges\": [1, 2]}]}",
       Status::kInvalidArgument, "edge 3 is used by no cell"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\"], \"edges\": [{\"from\": \"a\", "
       "\"to\": \"a\"}], "
       "\"cells\": [{\"name\": \"c\", \"edges\": [1]}]}",
       Status::kInvalidArgument, "a loop"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\"}], \"cells\": [{\"name\": \"c\", \"edges\": [\"nope\"]}]}",
       Status::kMalformed, "unknown edge 'nope'"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\", \"b\"], \"edges\": [{\"from\": "
       "\"a\", \"to\": "
       "\"b\"}], \"cells\": [{\"name\": \"c\", \"edges\": [1.5]}]}",
       Status::kMalformed, "integer"},
      {"{\"format\": \"ssmkit-cell-complex\", \"vertices\": [\"a\"", Status::kMalformed,
       "expected ',' or ']'"},
  };
  for (const BadCase& c : cases) {
    CellComplex k;
    Diagnostics diag;
    EXPECT_EQ(parse_complex_json(c.text, &k, diag), c.code) << c.text;
    EXPECT_NE(std::string(diag.message()).find(c.needle), std::string::npos)
        << c.text << "\n -> " << diag.message();
  }
}

TEST(CorrespondComplex, ReadFileNamesThePath) {
  CellComplex k;
  Diagnostics diag;
  EXPECT_NE(read_complex_json("/nonexistent/complex.json", &k, diag), Status::kOk);
  EXPECT_NE(std::string(diag.message()).find("/nonexistent/complex.json"), std::string::npos)
      << diag.message();
  ASSERT_EQ(read_complex_json(SSM_SOURCE_DIR "/data/complexes/infant-neurocranium.json", &k, diag),
            Status::kOk)
      << diag.message();
  EXPECT_EQ(k.cells.size(), 4u);
}

}  // namespace
}  // namespace ssm::correspond
