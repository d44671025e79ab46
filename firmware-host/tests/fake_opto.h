// An emulated Sylvac/TESA Opto instrument on the master end of a pseudo-terminal, for the host
// tests that drive the serial driver (and ssm-host) against a real tty.
#pragma once

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace ssmhost::testing {

// Sent as a reply: write what comes before it, then hang up (close the master).
inline constexpr char kHangUp = '\x04';

// An Opto instrument on the master end of a pty. `link` is a symlink to the slave (as udev's
// /dev/serial/by-id links are); replug() makes a new pty and points the link at it.
class FakeOpto {
 public:
  explicit FakeOpto(const std::string& dir) : link_(dir + "/ttyOPTO") { plug(); }
  ~FakeOpto() { unplug(); }

  const std::string& link() const { return link_; }
  // Replies to value requests ("?", "PRI"), in order; none queued: silence.
  void reply(const std::string& bytes) {
    std::lock_guard<std::mutex> lock(mu_);
    replies_.push_back(bytes);
  }
  void set_identification(const std::string& reply) {
    std::lock_guard<std::mutex> lock(mu_);
    ident_ = reply;
  }
  // Echo each request line before answering, as some duplex cables do.
  void set_echo(bool on) { echo_ = on; }
  std::vector<std::string> requests() {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_;
  }
  // The termios state of the slave as the host left it.
  termios slave_termios() const {
    termios t{};
    EXPECT_EQ(tcgetattr(keep_slave_, &t), 0);
    return t;
  }
  void unplug() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    hang_up();
  }
  void replug() {
    unplug();
    plug();
  }

 private:
  void plug() {
    master_ = posix_openpt(O_RDWR | O_NOCTTY);
    ASSERT_GE(master_, 0);
    ASSERT_EQ(grantpt(master_), 0);
    ASSERT_EQ(unlockpt(master_), 0);
    const std::string slave = ptsname(master_);
    // Kept open so that the master does not see a hang-up while the host has the port closed.
    keep_slave_ = open(slave.c_str(), O_RDWR | O_NOCTTY);
    ASSERT_GE(keep_slave_, 0);
    const std::string tmp = link_ + ".new";
    unlink(tmp.c_str());
    ASSERT_EQ(symlink(slave.c_str(), tmp.c_str()), 0);
    ASSERT_EQ(rename(tmp.c_str(), link_.c_str()), 0);
    stop_ = false;
    thread_ = std::thread([this] { serve(); });
  }
  void hang_up() {
    std::lock_guard<std::mutex> lock(fd_mu_);
    if (master_ >= 0) close(master_);
    if (keep_slave_ >= 0) close(keep_slave_);
    master_ = keep_slave_ = -1;
  }
  void serve() {
    std::string pending;
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (poll(&p, 1, 10) <= 0 || !(p.revents & POLLIN)) continue;
      char buf[64];
      const ssize_t n = read(master_, buf, sizeof buf);
      if (n <= 0) continue;
      pending.append(buf, static_cast<size_t>(n));
      for (size_t cr; (cr = pending.find('\r')) != std::string::npos;) {
        const std::string req = pending.substr(0, cr);
        pending.erase(0, cr + 1);
        std::string answer;
        bool have = false;
        {
          std::lock_guard<std::mutex> lock(mu_);
          requests_.push_back(req);
          if (req == "ID?") {
            answer = ident_;
            have = !ident_.empty();
          } else if (!replies_.empty()) {
            answer = replies_.front();
            replies_.pop_front();
            have = true;
          }
        }
        if (echo_) answer = req + "\r" + answer;
        if (!have && !echo_) continue;
        const bool hang = !answer.empty() && answer.back() == kHangUp;
        if (hang) answer.pop_back();
        if (!answer.empty()) {
          EXPECT_EQ(write(master_, answer.data(), answer.size()),
                    static_cast<ssize_t>(answer.size()));
        }
        if (hang) {
          std::this_thread::sleep_for(std::chrono::milliseconds(30));  // let the host read the part
          hang_up();
          return;
        }
      }
    }
  }

  std::string link_;
  int master_ = -1;
  int keep_slave_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> echo_{false};
  std::mutex mu_, fd_mu_;
  std::deque<std::string> replies_;
  std::vector<std::string> requests_;
  std::string ident_ = "SY289.1\r";
};

}  // namespace ssmhost::testing
