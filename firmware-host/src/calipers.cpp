#include "calipers.h"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>

#include <cstring>

namespace ssmhost {
namespace {

int remaining_ms(int64_t deadline_ns) {
  const int64_t left = (deadline_ns - now_ns()) / 1000000;
  return left <= 0 ? 0 : static_cast<int>(left);
}

std::string hex_report(const uint8_t* data, size_t size) {
  std::string out;
  char b[4];
  for (size_t i = 0; i < size; ++i) {
    std::snprintf(b, sizeof b, "%s%02X", i ? " " : "", data[i]);
    out += b;
  }
  return out;
}

// Shared by the device-backed drivers: keeps the port open, re-finds it after a disconnect.
class DeviceSource : public ReadingSource {
 public:
  DeviceSource(const AllowEntry& entry, DeviceLogFn log, void* user)
      : port_(entry, log, user), log_(log), log_user_(user) {}

  ssm_status next(int timeout_ms, Reading* out, Error* error) override {
    *out = Reading{};
    out->timestamp_ns = now_ns();
    if (!port_.is_open()) {
      const ssm_status s = port_.acquire(error);
      if (s != SSM_OK) {
        out->device = device_label();
        return s;
      }
      const ssm_status setup = on_open(error);
      if (setup != SSM_OK) {
        out->device = device_label();
        port_.close();
        return setup;
      }
    }
    out->device = port_.info().id();
    out->serial = port_.info().serial;
    const ssm_status s =
        read_one(now_ns() + static_cast<int64_t>(timeout_ms) * 1000000, out, error);
    out->timestamp_ns = now_ns();
    return s;
  }

 protected:
  virtual ssm_status on_open(Error*) { return SSM_OK; }
  virtual ssm_status read_one(int64_t deadline_ns, Reading* out, Error* error) = 0;
  uint32_t instruments() const override { return port_.entry().instruments; }
  std::string device() const override { return device_label(); }
  std::string device_label() const {
    DeviceInfo d;
    d.transport = port_.entry().transport;
    d.vid = port_.entry().vid;
    d.pid = port_.entry().pid;
    d.path = port_.entry().path;
    return d.id();
  }
  Port port_;
  DeviceLogFn log_;
  void* log_user_;
};

class WedgeSource final : public DeviceSource {
 public:
  using DeviceSource::DeviceSource;
  const char* name() const override { return "wedge"; }
  bool types_into_terminal() const override { return true; }

 protected:
  ssm_status on_open(Error*) override {
    decoder_.reset();
    return SSM_OK;
  }
  ssm_status read_one(int64_t deadline, Reading* out, Error* error) override {
    for (;;) {
      uint8_t report[kBootReportSize];
      size_t n = 0;
      // Exactly one report's length: hidraw delivers reports whole, and a stream-backed node
      // (as under umockdev) must not glue two together.
      const ssm_status s = port_.read(0, report, sizeof report, &n, remaining_ms(deadline), error);
      if (s != SSM_OK) {
        out->raw = escape_bytes(decoder_.pending());
        // Whatever was typed without Enter is dropped: digits left over from a timed-out
        // reading must never become the start of the next one.
        decoder_.reset();
        return s;
      }
      const WedgeDecoder::Event e = decoder_.feed(report, n);
      if (e == WedgeDecoder::Event::kNone) {
        if (remaining_ms(deadline) == 0) {
          out->raw = escape_bytes(decoder_.pending());
          decoder_.reset();
          return fail(error, SSM_ERROR_TIMEOUT, "no Enter before the timeout");
        }
        continue;
      }
      out->raw = escape_bytes(decoder_.line() + "\r");
      if (e == WedgeDecoder::Event::kRejected) {
        if (n != kBootReportSize) out->raw = "short report: " + hex_report(report, n);
        return fail(error, decoder_.error().status, "%s", decoder_.error().message.c_str());
      }
      out->value_mm = decoder_.value_mm();
      return SSM_OK;
    }
  }

 private:
  WedgeDecoder decoder_;
};

class DigimaticSource final : public DeviceSource {
 public:
  using DeviceSource::DeviceSource;
  const char* name() const override { return "digimatic"; }

 protected:
  ssm_status read_one(int64_t deadline, Reading* out, Error* error) override {
    uint8_t report[kDigimaticReportSize];
    size_t n = 0;
    const ssm_status s = port_.read(0, report, sizeof report, &n, remaining_ms(deadline), error);
    if (s != SSM_OK) return s;
    out->raw = hex_report(report, n);
    DigimaticNibbles nibbles{};
    const ssm_status r = decode_digimatic_report(report, n, &nibbles, error);
    if (r != SSM_OK) return r;
    return decode_digimatic(nibbles, &out->value_mm, error);
  }
};

class ItnSource final : public DeviceSource {
 public:
  using DeviceSource::DeviceSource;
  const char* name() const override { return "itn"; }

 protected:
  // Switches the cable into vendor mode and checks it answers.
  ssm_status on_open(Error* error) override {
    ssm_status s = port_.control(itn::kOut, itn::kRequestMode, itn::kVendorModeValue, 0, nullptr, 0,
                                 nullptr, 1000, error);
    if (s != SSM_OK) return s;
    uint8_t status = 0;
    size_t got = 0;
    s = port_.control(itn::kIn, itn::kRequestStatus, 0, 0, &status, 1, &got, 1000, error);
    if (s != SSM_OK) return s;
    if (got != 1 || status != 0x01) {
      return fail(error, SSM_ERROR_DEVICE,
                  "USB-ITN did not enter vendor mode (status %u, %zu bytes)", status, got);
    }
    lines_.reset();
    return SSM_OK;
  }

  ssm_status read_one(int64_t deadline, Reading* out, Error* error) override {
    // Drop reports still queued from an earlier request (a reply that came after its timeout),
    // so that this request's reply is the one decoded.
    for (int i = 0; i < 16; ++i) {
      uint8_t stale[itn::kReportSize];
      size_t n = 0;
      Error ignored;
      if (port_.read(itn::kInterruptIn, stale, sizeof stale, &n, 20, &ignored) != SSM_OK) break;
    }
    if (!port_.is_open()) return fail(error, SSM_ERROR_DISCONNECTED, "USB-ITN disconnected");
    uint8_t command[2] = {'1', '\r'};
    ssm_status s = port_.control(itn::kOut, itn::kRequestCommand, 0, 0, command, 2, nullptr,
                                 remaining_ms(deadline) + 1, error);
    if (s != SSM_OK) return s;
    lines_.reset();
    std::string received;
    for (;;) {
      uint8_t report[itn::kReportSize];
      size_t n = 0;
      s = port_.read(itn::kInterruptIn, report, sizeof report, &n, remaining_ms(deadline), error);
      if (s != SSM_OK) {
        out->raw = escape_bytes(received);
        return s;
      }
      received.append(reinterpret_cast<const char*>(report), n);
      size_t used = 0;
      const LineAssembler::Event e = lines_.feed(report, n, &used);
      if (e == LineAssembler::Event::kOverflow) {
        out->raw = escape_bytes(received);
        return fail(error, SSM_ERROR_MALFORMED, "USB-ITN reply longer than a frame without CR");
      }
      if (e == LineAssembler::Event::kLine) {
        out->raw = escape_bytes(lines_.line() + "\r");
        return decode_itn_line(lines_.line(), LengthUnit::kMillimetre, &out->value_mm, error);
      }
      if (remaining_ms(deadline) == 0) {
        out->raw = escape_bytes(received);
        return fail(error, SSM_ERROR_TIMEOUT, "USB-ITN reply without CR before the timeout");
      }
    }
  }

 private:
  LineAssembler lines_{64};
};

// Sylvac / TESA "Opto" over a serial port: a request line, one CR-terminated reply.
class OptoSource final : public DeviceSource {
 public:
  using DeviceSource::DeviceSource;
  const char* name() const override { return "opto"; }

 protected:
  // Asks for the identification; an instrument that does not answer (or does not know the
  // command) is still used, and the log says it was not identified.
  ssm_status on_open(Error* error) override {
    identification_.clear();
    const std::string& command = port_.entry().ident;
    if (command.empty()) return SSM_OK;
    std::string line, raw;
    Error why;
    ssm_status s = request(command, now_ns() + kIdentTimeoutMs * 1000000, &line, &raw, &why);
    if (s == SSM_ERROR_DISCONNECTED) {
      if (error != nullptr) *error = why;
      return s;
    }
    OptoReply reply;
    if (s == SSM_OK) s = decode_opto_line(line, LengthUnit::kMillimetre, &reply, &why);
    if (s == SSM_OK && reply.kind != OptoReply::Kind::kIdentification) {
      s = fail(&why, SSM_ERROR_MALFORMED, "a value where the identification was expected");
    }
    DeviceInfo info = port_.info();
    if (s == SSM_OK) {
      identification_ = reply.identification;
      info.serial = identification_;
      info.product = identification_;
      if (log_ != nullptr) log_(log_user_, "identified", info, ("reply " + raw).c_str());
    } else if (log_ != nullptr) {
      const std::string detail =
          "not identified (" + command + "): " + why.message + "; raw " + raw;
      log_(log_user_, "identified", info, detail.c_str());
    }
    return SSM_OK;
  }

  ssm_status read_one(int64_t deadline, Reading* out, Error* error) override {
    out->serial = identification_;
    std::string line;
    const ssm_status s = request(port_.entry().request, deadline, &line, &out->raw, error);
    if (s != SSM_OK) return s;
    OptoReply reply;
    const ssm_status d = decode_opto_line(
        line, port_.entry().inch ? LengthUnit::kInch : LengthUnit::kMillimetre, &reply, error);
    if (d != SSM_OK) return d;
    if (reply.kind != OptoReply::Kind::kValue) {
      return fail(error, SSM_ERROR_MALFORMED, "identification '%s' where a value was expected",
                  line.c_str());
    }
    // The Opto value format always has a fraction: "+12" is a truncated reply, not 12 mm.
    const size_t point = line.find('.');
    if (point == std::string::npos || point + 1 >= line.size() || line[point + 1] < '0' ||
        line[point + 1] > '9') {
      return fail(error, SSM_ERROR_MALFORMED, "Opto reply '%s' has no decimal fraction",
                  out->raw.c_str());
    }
    out->value_mm = reply.value_mm;
    return SSM_OK;
  }

 private:
  static constexpr int64_t kIdentTimeoutMs = 500;

  // Sends `command` + CR and reads one CR-terminated line before the deadline.
  ssm_status request(const std::string& command, int64_t deadline, std::string* line,
                     std::string* raw, Error* error) {
    // Replies that came after an earlier request's timeout are dropped, so that the line read
    // below answers this request.
    for (int i = 0; i < 16; ++i) {
      uint8_t stale[64];
      size_t n = 0;
      Error ignored;
      if (port_.read(0, stale, sizeof stale, &n, 0, &ignored) != SSM_OK) break;
    }
    if (!port_.is_open()) return fail(error, SSM_ERROR_DISCONNECTED, "Opto port disconnected");
    const std::string out = command + "\r";
    ssm_status s = port_.write(0, reinterpret_cast<const uint8_t*>(out.data()), out.size(),
                               remaining_ms(deadline) + 1, error);
    if (s != SSM_OK) return s;
    lines_.reset();
    std::string received;
    bool echo_seen = false;
    for (;;) {
      uint8_t chunk[64];
      size_t n = 0;
      s = port_.read(0, chunk, sizeof chunk, &n, remaining_ms(deadline), error);
      if (s != SSM_OK) {
        *raw = escape_bytes(received);
        if (s == SSM_ERROR_TIMEOUT)
          return fail(error, s, "Opto: no complete reply (CR) to '%s' before the timeout",
                      command.c_str());
        return s;
      }
      for (size_t off = 0; off < n;) {
        size_t used = 0;
        const LineAssembler::Event e = lines_.feed(chunk + off, n - off, &used);
        received.append(reinterpret_cast<const char*>(chunk + off), used);
        off += used;
        // With PARMRK (device.cpp) a parity or framing error arrives as 0xFF 0x00 <byte>; 0xFF
        // is no 7-bit character, so it marks a damaged reply.
        if (received.find('\xFF') != std::string::npos) {
          *raw = escape_bytes(received);
          return fail(error, SSM_ERROR_CHECKSUM, "Opto reply with a parity or framing error");
        }
        if (e == LineAssembler::Event::kOverflow) {
          *raw = escape_bytes(received);
          return fail(error, SSM_ERROR_MALFORMED, "Opto reply longer than %zu bytes without CR",
                      kMaxLine);
        }
        if (e != LineAssembler::Event::kLine) continue;
        // Instruments behind a duplex cable may echo the command line first; the answer follows.
        if (lines_.line() == command && !echo_seen) {
          echo_seen = true;
          continue;
        }
        *raw = escape_bytes(received);
        *line = lines_.line();
        return SSM_OK;  // bytes after the CR (an LF) are dropped before the next request
      }
      if (remaining_ms(deadline) == 0) {
        *raw = escape_bytes(received);
        return fail(error, SSM_ERROR_TIMEOUT,
                    "Opto: no complete reply (CR) to '%s' before the timeout", command.c_str());
      }
    }
  }

  static constexpr size_t kMaxLine = 32;
  LineAssembler lines_{kMaxLine};
  std::string identification_;
};

}  // namespace

void TypedSource::flush_terminal() {
  const int fd = fileno(in_);
  if (fd < 0 || !isatty(fd)) return;
  tcflush(fd, TCIFLUSH);
  pending_.clear();
}

ssm_status TypedSource::next(int timeout_ms, Reading* out, Error* error) {
  *out = Reading{};
  out->device = "typed";
  out->timestamp_ns = now_ns();
  std::string line;
  const int fd = fileno(in_);
  if (fd < 0) {
    // A stream without a descriptor (in memory): no waiting possible, read it as it is.
    char buf[256];
    if (std::fgets(buf, sizeof buf, in_) == nullptr)
      return fail(error, SSM_ERROR_IO, "input ended");
    line = buf;
  } else {
    // Our own buffer over read(2), so that poll() sees exactly what is still unread and the
    // timeout holds for terminals and pipes alike.
    const int64_t deadline = now_ns() + static_cast<int64_t>(timeout_ms) * 1000000;
    for (;;) {
      const size_t eol = pending_.find('\n');
      if (eol != std::string::npos) {
        line = pending_.substr(0, eol + 1);
        pending_.erase(0, eol + 1);
        break;
      }
      if (eof_) {
        if (pending_.empty()) return fail(error, SSM_ERROR_IO, "input ended");
        line.swap(pending_);
        break;
      }
      pollfd p{fd, POLLIN, 0};
      const int r = poll(&p, 1, remaining_ms(deadline));
      if (r == 0) return fail(error, SSM_ERROR_TIMEOUT, "nothing typed within %d ms", timeout_ms);
      if (r < 0) {
        if (errno == EINTR) continue;
        return fail(error, SSM_ERROR_IO, "input: %s", std::strerror(errno));
      }
      char buf[256];
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        eof_ = true;
      } else {
        pending_.append(buf, static_cast<size_t>(n));
        if (pending_.size() > 4096)
          return fail(error, SSM_ERROR_MALFORMED, "typed line longer than 4 KiB");
      }
    }
  }
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  out->raw = escape_bytes(line);
  out->timestamp_ns = now_ns();
  return parse_length_text(line, LengthUnit::kMillimetre, &out->value_mm, error);
}

std::unique_ptr<ReadingSource> make_caliper(const AllowEntry& entry, DeviceLogFn log, void* user) {
  switch (entry.driver) {
    case DriverKind::kWedge: return std::make_unique<WedgeSource>(entry, log, user);
    case DriverKind::kDigimatic: return std::make_unique<DigimaticSource>(entry, log, user);
    case DriverKind::kItn: return std::make_unique<ItnSource>(entry, log, user);
    case DriverKind::kOpto: return std::make_unique<OptoSource>(entry, log, user);
    case DriverKind::kScanner: return nullptr;
  }
  return nullptr;
}

}  // namespace ssmhost
