// The one command-line parser of ssmkit and ssm-host (tools/common/argument_parser.h): values,
// switches, repeated flags, positional arguments, numbers, and messages that name the flag.
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "common/argument_parser.h"

namespace ssmtools {
namespace {

using Outcome = ArgumentParser::Outcome;

// argv from a list of words (the parser never writes to it).
struct Args {
  explicit Args(std::vector<std::string> words) : storage(std::move(words)) {
    for (std::string& w : storage) pointers.push_back(w.data());
  }
  int argc() const { return static_cast<int>(pointers.size()); }
  char** argv() { return pointers.data(); }
  std::vector<std::string> storage;
  std::vector<char*> pointers;
};

struct Parsed {
  const char* out = nullptr;
  std::string name;
  bool truth = false;
  double scale = 1;
  unsigned threads = 0;
  std::vector<std::string> inputs;
  std::vector<std::string> loose;
  // The words parsed: `out` points into them (as a program's flags point into its argv).
  std::unique_ptr<Args> args;
};

Outcome parse(const std::vector<std::string>& words, Parsed* p, std::string* error,
              bool with_positional = false) {
  ArgumentParser parser;
  parser.value("--out", &p->out);
  parser.value("--name", &p->name);
  parser.flag("--truth", &p->truth);
  parser.number("--scale", 0, kNoBound, &p->scale, Interval::kOpenBelow);
  parser.whole("--threads", 1, 64, &p->threads);
  parser.repeated("--input", &p->inputs);
  if (with_positional) parser.positional(&p->loose);
  p->args = std::make_unique<Args>(words);
  return parser.parse(p->args->argc(), p->args->argv(), error);
}

TEST(ArgumentParser, TakesEveryKindOfArgument) {
  Parsed p;
  std::string error;
  ASSERT_EQ(parse({"--out", "a.stl", "--truth", "--scale", "2.5", "--threads", "4", "--input", "x",
                   "--name", "n", "--input", "y"},
                  &p, &error),
            Outcome::kOk)
      << error;
  EXPECT_STREQ(p.out, "a.stl");
  EXPECT_EQ(p.name, "n");
  EXPECT_TRUE(p.truth);
  EXPECT_EQ(p.scale, 2.5);
  EXPECT_EQ(p.threads, 4u);
  EXPECT_EQ(p.inputs, (std::vector<std::string>{"x", "y"}));
  EXPECT_TRUE(error.empty());
}

TEST(ArgumentParser, DefaultsStayWhenAFlagIsAbsentAndTheLastValueWins) {
  Parsed p;
  std::string error;
  ASSERT_EQ(parse({"--name", "first", "--name", "second"}, &p, &error), Outcome::kOk);
  EXPECT_EQ(p.name, "second");
  EXPECT_EQ(p.out, nullptr);
  EXPECT_FALSE(p.truth);
  EXPECT_EQ(p.scale, 1.0);
  EXPECT_EQ(p.threads, 0u);
  ASSERT_EQ(parse({}, &p, &error), Outcome::kOk);
}

TEST(ArgumentParser, MessagesNameTheFlagAndTheValue) {
  Parsed p;
  std::string error;
  EXPECT_EQ(parse({"--truth", "--out"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--out needs a value");
  EXPECT_EQ(parse({"--threads", "0"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--threads 0 is outside [1, 64]");
  EXPECT_EQ(p.threads, 0u);  // untouched
  EXPECT_EQ(parse({"--scale", "nan"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--scale 'nan' is not a finite number");
  EXPECT_EQ(parse({"--scale", "0"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--scale 0 is not greater than 0");
  EXPECT_EQ(parse({"--threads", "1e3"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--threads '1e3' is not a whole number in [1, 64]");
  EXPECT_EQ(parse({"--out", "o", "--bogus", "1"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "unknown argument '--bogus'");
  EXPECT_EQ(parse({"loose"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "unknown argument 'loose'");
}

TEST(ArgumentParser, TheFirstProblemStopsTheParse) {
  Parsed p;
  std::string error;
  EXPECT_EQ(parse({"--threads", "99", "--bogus"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "--threads 99 is outside [1, 64]");
  EXPECT_EQ(parse({"--bogus", "--threads", "99"}, &p, &error), Outcome::kError);
  EXPECT_EQ(error, "unknown argument '--bogus'");
}

TEST(ArgumentParser, HelpStopsAtOnce) {
  Parsed p;
  std::string error;
  EXPECT_EQ(parse({"--help"}, &p, &error), Outcome::kHelp);
  EXPECT_EQ(parse({"--truth", "-h", "--bogus"}, &p, &error), Outcome::kHelp);
  EXPECT_TRUE(p.truth);
  EXPECT_EQ(parse({"--bogus", "--help"}, &p, &error), Outcome::kError);
}

TEST(ArgumentParser, PositionalArgumentsWhenAsked) {
  Parsed p;
  std::string error;
  ASSERT_EQ(parse({"a", "--truth", "-", "b"}, &p, &error, true), Outcome::kOk) << error;
  EXPECT_EQ(p.loose, (std::vector<std::string>{"a", "-", "b"}));
  EXPECT_EQ(parse({"a", "-x"}, &p, &error, true), Outcome::kError);
  EXPECT_EQ(error, "unknown argument '-x'");
}

TEST(ArgumentParser, CustomHandlersCheckTheirValue) {
  ArgumentParser parser;
  std::string mode;
  parser.custom("--mode", [&mode](const char* text, std::string* error) {
    if (std::string(text) != "fast" && std::string(text) != "exact") {
      *error = std::string("--mode '") + text + "' is not fast or exact";
      return false;
    }
    mode = text;
    return true;
  });
  std::string error;
  Args good({"--mode", "exact"});
  ASSERT_EQ(parser.parse(good.argc(), good.argv(), &error), Outcome::kOk);
  EXPECT_EQ(mode, "exact");
  Args bad({"--mode", "slow"});
  EXPECT_EQ(parser.parse(bad.argc(), bad.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "--mode 'slow' is not fast or exact");
  EXPECT_EQ(mode, "exact");
}

TEST(ArgumentParser, LabelsUnknownWordAndPositionalHandlers) {
  ArgumentParser parser;
  double noise = 0;
  unsigned modes = 0;
  const char* model = nullptr;
  parser.number("--noise", 0, 100, &noise, Interval::kClosed, "--noise (mm)");
  parser.whole("--modes", 1, 10, &modes, "--modes (count)");
  parser.unknown_word("option");
  parser.positional([&model](const char* text, std::string* error) {
    if (model != nullptr) {
      *error = std::string("unexpected argument '") + text + "'";
      return false;
    }
    model = text;
    return true;
  });
  std::string error;
  Args noisy({"--noise", "200"});
  EXPECT_EQ(parser.parse(noisy.argc(), noisy.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "--noise (mm) 200 is outside [0, 100]");
  Args many({"--modes", "11"});
  EXPECT_EQ(parser.parse(many.argc(), many.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "--modes (count) 11 is outside [1, 10]");
  Args unknown({"--bogus"});
  EXPECT_EQ(parser.parse(unknown.argc(), unknown.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "unknown option '--bogus'");
  EXPECT_TRUE(parser.stopped_at_unknown());
  EXPECT_EQ(parser.parse(many.argc(), many.argv(), &error), Outcome::kError);
  EXPECT_FALSE(parser.stopped_at_unknown());
  Args two({"m.ssm", "--noise", "1.5", "other"});
  EXPECT_EQ(parser.parse(two.argc(), two.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "unexpected argument 'other'");
  EXPECT_STREQ(model, "m.ssm");
  EXPECT_EQ(noise, 1.5);
}

TEST(ArgumentParser, AMissingValueCanCountAsUnknown) {
  ArgumentParser parser;
  const char* out = nullptr;
  parser.value("--out", &out);
  parser.unknown_word("or incomplete option");
  parser.missing_value_is_unknown();
  std::string error;
  Args missing({"--out"});
  EXPECT_EQ(parser.parse(missing.argc(), missing.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "unknown or incomplete option '--out'");
  EXPECT_TRUE(parser.stopped_at_unknown());
}

TEST(ArgumentParser, AFlagCanSayWhatItNeeds) {
  ArgumentParser parser;
  const char* model = nullptr;
  parser.value("--model", &model);
  parser.needs("--model", "a MODEL file");
  std::string error;
  Args missing({"--model"});
  EXPECT_EQ(parser.parse(missing.argc(), missing.argv(), &error), Outcome::kError);
  EXPECT_EQ(error, "--model needs a MODEL file");
  EXPECT_FALSE(parser.stopped_at_unknown());
}

}  // namespace
}  // namespace ssmtools
