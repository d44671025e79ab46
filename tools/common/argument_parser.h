// The one command-line parser of ssmkit's commands and ssm-host: flags with a value
// ("--out F"), switches ("--truth"), repeated flags, positional arguments, and numbers through
// number_parse.h. Header-only, exception-free and kernel-free, like number_parse.h.
//
// Arguments are read left to right; the first problem stops the parse with one message that
// names the flag and quotes the bad value (the caller prefixes its program name):
//   --out needs a value
//   --threads 0 is outside [1, 64]            (number_parse.h's wording)
//   unknown argument 'x'                      (the word is set by unknown_word())
// "--help" and "-h" stop the parse at once with Outcome::kHelp (what came before is checked,
// what comes after is not). A flag given twice keeps the last value, unless it is repeated().
#pragma once

#include <cstdint>
#include <cstdio>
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
  // --flag X: a finite decimal double within the range (number_parse.h); messages name
  // `label` (e.g. "--noise (mm)") when given, else the flag.
  void number(const char* flag, double min, double max, double* out,
              Interval interval = Interval::kClosed, const char* label = nullptr) {
    const char* name = label != nullptr ? label : flag;
    custom(flag, [name, min, max, out, interval](const char* text, std::string* error) {
      return parse_decimal_double(text, min, max, name, out, error, interval);
    });
  }
  // --flag N: a decimal whole number within [min, max] (number_parse.h).
  template <typename Unsigned>
  void whole(const char* flag, uint64_t min, uint64_t max, Unsigned* out,
             const char* label = nullptr) {
    const char* name = label != nullptr ? label : flag;
    custom(flag, [name, min, max, out](const char* text, std::string* error) {
      return parse_decimal_uint_as(text, min, max, name, out, error);
    });
  }
  // The missing-value message of an added flag: "FLAG needs WHAT" (default "a value").
  void needs(const char* flag, const char* what) {
    for (Rule& rule : rules_) {
      if (std::strcmp(rule.name, flag) == 0) rule.needs = what;
    }
  }
  // --flag VALUE checked and stored by `take`.
  void custom(const char* flag, Handler take) {
    Rule rule;
    rule.name = flag;
    rule.takes_value = true;
    rule.take = std::move(take);
    rules_.push_back(std::move(rule));
  }
  // Arguments that are not flags (not starting with "-", or exactly "-") go to *out, or to
  // `take` (which may refuse one); without either they are unknown arguments.
  void positional(std::vector<std::string>* out) {
    positional_ = [out](const char* text, std::string*) {
      out->emplace_back(text);
      return true;
    };
  }
  void positional(Handler take) { positional_ = std::move(take); }
  // The word of the unknown-flag message: "unknown argument 'x'" (default) or e.g. "option".
  void unknown_word(const char* word) { unknown_word_ = word; }
  // A flag without its value is refused like an unknown one ("unknown WORD '--out'"), for
  // programs that say "unknown or incomplete option".
  void missing_value_is_unknown() { missing_value_is_unknown_ = true; }

  Outcome parse(int argc, char** argv, std::string* error) {
    unknown_ = false;
    for (int i = 0; i < argc; ++i) {
      const char* arg = argv[i];
      if (std::strcmp(arg, "--help") == 0 || std::strcmp(arg, "-h") == 0) return Outcome::kHelp;
      const Rule* rule = find(arg);
      if (rule == nullptr) {
        if (positional_ && (arg[0] != '-' || arg[1] == '\0')) {
          if (!positional_(arg, error)) return Outcome::kError;
          continue;
        }
        *error = std::string("unknown ") + unknown_word_ + " '" + arg + "'";
        unknown_ = true;
        return Outcome::kError;
      }
      const char* text = nullptr;
      if (rule->takes_value) {
        if (i + 1 >= argc) {
          if (missing_value_is_unknown_) {
            *error = std::string("unknown ") + unknown_word_ + " '" + arg + "'";
            unknown_ = true;
          } else {
            *error = std::string(arg) + " needs " + rule->needs;
          }
          return Outcome::kError;
        }
        text = argv[++i];
      }
      if (!rule->take(text, error)) return Outcome::kError;
    }
    return Outcome::kOk;
  }

  // Whether the last parse() stopped at an unknown flag or argument (some commands print their
  // usage then).
  bool stopped_at_unknown() const { return unknown_; }

  // parse(), printing an error as "PROGRAM: MESSAGE" on stderr (nothing when a handler refused
  // with an empty message: it printed its own).
  Outcome parse_or_report(const char* program, int argc, char** argv) {
    std::string error;
    const Outcome outcome = parse(argc, argv, &error);
    if (outcome == Outcome::kError && !error.empty()) {
      std::fprintf(stderr, "%s: %s\n", program, error.c_str());
    }
    return outcome;
  }

 private:
  struct Rule {
    const char* name = "";
    bool takes_value = true;
    const char* needs = "a value";
    Handler take;
  };

  const Rule* find(const char* arg) const {
    for (const Rule& rule : rules_) {
      if (std::strcmp(rule.name, arg) == 0) return &rule;
    }
    return nullptr;
  }

  std::vector<Rule> rules_;
  Handler positional_;
  const char* unknown_word_ = "argument";
  bool missing_value_is_unknown_ = false;
  bool unknown_ = false;
};

}  // namespace ssmtools
