// The one command-line parser of ssmkit's commands and ssm-host: flags with a value
// ("--out F"), switches ("--truth"), repeated flags, positional arguments, and numbers through
// number_parse.h. Header-only, exception-free and kernel-free, like number_parse.h.
//
// Arguments are read left to right; the first problem stops the parse with one message that
// names the flag and quotes the bad value (the caller prefixes its program name):
//   --out needs a value
//   --threads 0 is outside [1, 64]            (number_parse.h's wording)
//   unknown argument 'x'
// "--help" and "-h" stop the parse at once with Outcome::kHelp (what came before is checked,
// what comes after is not). A flag given twice keeps the last value, unless it is repeated().
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "common/number_parse.h"

namespace ssmtools {

class ArgumentParser {
 public:
  enum class Outcome { kOk, kHelp, kError };

  // A flag whose value is checked and stored by `take` (true) or refused with *error (false).
  using Handler = std::function<bool(const char* value, std::string* error)>;

  // --flag VALUE into *out (the pointer stays into argv).
  void value(const char* flag, const char** out) {
    custom(flag, [out](const char* text, std::string*) {
      *out = text;
      return true;
    });
  }
  void value(const char* flag, std::string* out) {
    custom(flag, [out](const char* text, std::string*) {
      *out = text;
      return true;
    });
  }
  // --flag VALUE, any number of times, each appended to *out.
  void repeated(const char* flag, std::vector<std::string>* out) {
    custom(flag, [out](const char* text, std::string*) {
      out->emplace_back(text);
      return true;
    });
  }
  // --flag alone: sets *out to true.
  void flag(const char* name, bool* out) {
    Rule rule;
    rule.name = name;
    rule.takes_value = false;
    rule.take = [out](const char*, std::string*) {
      *out = true;
      return true;
    };
    rules_.push_back(std::move(rule));
  }
  // --flag X: a finite decimal double within the range (number_parse.h).
  void number(const char* flag, double min, double max, double* out,
              Interval interval = Interval::kClosed) {
    custom(flag, [flag, min, max, out, interval](const char* text, std::string* error) {
      return parse_decimal_double(text, min, max, flag, out, error, interval);
    });
  }
  // --flag N: a decimal whole number within [min, max] (number_parse.h).
  template <typename Unsigned>
  void whole(const char* flag, uint64_t min, uint64_t max, Unsigned* out) {
    custom(flag, [flag, min, max, out](const char* text, std::string* error) {
      return parse_decimal_uint_as(text, min, max, flag, out, error);
    });
  }
  // --flag VALUE checked and stored by `take`.
  void custom(const char* flag, Handler take) {
    Rule rule;
    rule.name = flag;
    rule.takes_value = true;
    rule.take = std::move(take);
    rules_.push_back(std::move(rule));
  }
  // Arguments that are not flags (not starting with "-", or exactly "-") go to *out; without
  // this they are unknown arguments.
  void positional(std::vector<std::string>* out) { positional_ = out; }

  Outcome parse(int argc, char** argv, std::string* error) {
    for (int i = 0; i < argc; ++i) {
      const char* arg = argv[i];
      if (std::strcmp(arg, "--help") == 0 || std::strcmp(arg, "-h") == 0) return Outcome::kHelp;
      const Rule* rule = find(arg);
      if (rule == nullptr) {
        if (positional_ != nullptr && (arg[0] != '-' || arg[1] == '\0')) {
          positional_->emplace_back(arg);
          continue;
        }
        *error = std::string("unknown argument '") + arg + "'";
        return Outcome::kError;
      }
      const char* text = nullptr;
      if (rule->takes_value) {
        if (i + 1 >= argc) {
          *error = std::string(arg) + " needs a value";
          return Outcome::kError;
        }
        text = argv[++i];
      }
      if (!rule->take(text, error)) return Outcome::kError;
    }
    return Outcome::kOk;
  }

 private:
  struct Rule {
    const char* name = "";
    bool takes_value = true;
    Handler take;
  };

  const Rule* find(const char* arg) const {
    for (const Rule& rule : rules_) {
      if (std::strcmp(rule.name, arg) == 0) return &rule;
    }
    return nullptr;
  }

  std::vector<Rule> rules_;
  std::vector<std::string>* positional_ = nullptr;
};

}  // namespace ssmtools
