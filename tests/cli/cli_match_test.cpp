// ssmkit match as a user runs it: two generated skulls, two levels, the target resampled with
// the reference's cut topology (as `ssmkit correspond` writes it) and taken by `ssmkit build`;
// the --report JSON per level (F_h, sweeps, time, why it stopped, the error against the truth);
// bad input named, nothing written.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "cli_test_support.h"
#include "mesh/mesh_io.h"
#include "support/sanitized.h"

namespace ssm::test {
namespace {

const std::string kComplex =
    std::string(SSM_SOURCE_DIR) + "/data/complexes/infant-neurocranium.json";

TEST(CliMatch, TwoLevelsThenBuildAndBadInput) {
  const std::string dir = cli_scratch("CliMatch");
  ASSERT_EQ(
      ssmkit(dir, "population --count 2 --seed 5 --min-frequency 12 --max-frequency 14 --out '" +
                      dir + "/pop'")
          .exit_code,
      0);
  const std::string ref = dir + "/pop/healthy_0000.ply", target = dir + "/pop/healthy_0001.ply";
  const CliResult run =
      ssmkit(dir, "match --complex '" + kComplex + "' --reference '" + ref + "' --target '" +
                      target + "' --out '" + dir + "/t.ply' --reference-out '" + dir +
                      "/r.ply' --report '" + dir + "/report.json' --levels 2 --truth " +
                      // Under the sanitizers one coarse sweep (seen: 3.33 mm against 3.14).
                      (kSanitized ? "--max-sweeps 1 --h-min 1e-3" : "--max-sweeps 2 --h-min 1e-4"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // One level is the landmarks' complex, all fixed: the decomposition method of `ssmkit
  // correspond`; the second level's matching lowers the error against the ground truth.
  const CliResult one =
      ssmkit(dir, "match --complex '" + kComplex + "' --reference '" + ref + "' --target '" +
                      target + "' --out '" + dir + "/t1.ply' --levels 1 --truth");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const CliResult corr =
      ssmkit(dir, "correspond --complex '" + kComplex + "' --reference '" + ref + "' --target '" +
                      target + "' --out '" + dir + "/c.ply' --truth");
  ASSERT_EQ(corr.exit_code, 0) << corr.err;
  auto error_of = [](const std::string& out) {
    const size_t at = out.find("error mean ");
    return at == std::string::npos ? -1.0 : std::atof(out.c_str() + at + 11);
  };
  EXPECT_GT(error_of(one.out), 0.0) << one.out;
  EXPECT_EQ(error_of(one.out), error_of(corr.out)) << one.out << corr.out;
  EXPECT_LT(error_of(run.out), error_of(one.out)) << run.out << one.out;
  // The report: one entry per level; level 1 is scored like `--levels 1`, level 2 like stdout.
  const std::string report = read_bytes(dir + "/report.json");
  const size_t level1 = report.find("{\"level\": 1,"), level2 = report.find("{\"level\": 2,");
  ASSERT_NE(level1, std::string::npos) << report;
  ASSERT_NE(level2, std::string::npos) << report;
  EXPECT_EQ(report.find("{\"level\": 3,"), std::string::npos) << report;
  EXPECT_EQ(json_value(report, "cells", level1), 4.0);
  EXPECT_EQ(json_value(report, "cells", level2), 16.0);
  EXPECT_EQ(json_value(report, "vertices", level2), 13.0);
  // Level 1: every vertex fixed, nothing moves, F_h stays; it stops on the relative change.
  EXPECT_EQ(json_value(report, "moves", level1), 0.0);
  EXPECT_EQ(json_value(report, "F_final", level1), json_value(report, "F_initial", level1));
  EXPECT_NE(report.find("\"stop\": \"relative_change\"", level1), std::string::npos);
  EXPECT_GT(json_value(report, "moves", level2), 0.0);
  EXPECT_LT(json_value(report, "F_final", level2), json_value(report, "F_initial", level2));
  EXPECT_GE(json_value(report, "sweeps", level2), 1.0);
  EXPECT_LE(json_value(report, "sweeps", level2), kSanitized ? 1.0 : 2.0);
  EXPECT_GT(json_value(report, "seconds", level2), 0.0);
  // Two sweeps at most: stopped by them or by the relative change.
  const size_t stop2 = report.find("\"stop\": ", level2);
  ASSERT_NE(stop2, std::string::npos) << report;
  const std::string by_sweeps = "\"stop\": \"max_sweeps\"",
                    by_change = "\"stop\": \"relative_change\"";
  EXPECT_TRUE(report.compare(stop2, by_sweeps.size(), by_sweeps) == 0 ||
              report.compare(stop2, by_change.size(), by_change) == 0)
      << report.substr(stop2, 40);
  const size_t error1 = report.find("\"error_mm\"", level1);
  ASSERT_LT(error1, level2) << report;
  EXPECT_NEAR(json_value(report, "mean", error1), error_of(one.out), 0.0005) << report;
  const size_t error2 = report.find("\"error_mm\"", level2);
  ASSERT_NE(error2, std::string::npos) << report;
  EXPECT_NEAR(json_value(report, "mean", error2), error_of(run.out), 0.0005) << report;
  EXPECT_NE(report.find("\"outputs\""), std::string::npos) << report;
  // Progress per level on stderr: K^1 (the landmarks, all fixed) and its 1:4 refinement.
  EXPECT_NE(run.err.find("match: level 1: 5 vertices, 4 cells"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("match: level 2: 13 vertices, 16 cells"), std::string::npos) << run.err;
  TriangleMesh t, r;
  Diagnostics diag;
  ASSERT_EQ(read_mesh((dir + "/t.ply").c_str(), &t, diag), Status::kOk) << diag.message();
  ASSERT_EQ(read_mesh((dir + "/r.ply").c_str(), &r, diag), Status::kOk) << diag.message();
  EXPECT_EQ(t.vertex_count(), r.vertex_count());
  EXPECT_EQ(t.triangles, r.triangles);
  // In correspondence: `ssmkit build` takes them.
  std::FILE* f = std::fopen((dir + "/shapes.txt").c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("r.ply\nt.ply\n", f);
  std::fclose(f);
  const CliResult build = ssmkit(
      dir, "build --shapes '" + dir + "/shapes.txt' --out '" + dir + "/m.ssm' --date 2026-01-01");
  EXPECT_EQ(build.exit_code, 0) << build.err;
  // A missing landmarks file: named, nothing written.
  const CliResult missing =
      ssmkit(dir, "match --complex '" + kComplex + "' --reference '" + ref + "' --target '" +
                      target + "' --target-landmarks '" + dir + "/none.json' --out '" + dir +
                      "/u.ply' --report '" + dir + "/u.json'");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("none.json"), std::string::npos) << missing.err;
  EXPECT_FALSE(exists(dir + "/u.ply"));
  EXPECT_FALSE(exists(dir + "/u.json"));
  const CliResult usage = ssmkit(dir, "match --complex '" + kComplex + "' --levels 0");
  EXPECT_EQ(usage.exit_code, 2);
}

}  // namespace
}  // namespace ssm::test
