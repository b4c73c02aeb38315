// A serial line opened with termios: raw 8N1, no flow control, non-blocking reads with poll.
// Works on real ports (/dev/ttyUSB0, /dev/ttyACM0) and on the slave side of a pseudo-terminal
// (which accepts, and ignores, the baud rate).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace calfree::serial {

class SerialPort {
 public:
  enum class ReadResult { Data, Timeout, Closed };

  // Opens `path` at `baud` (one of the standard rates 1200..4000000). Throws BackendError when
  // the port cannot be opened or configured, std::invalid_argument for a rate termios lacks.
  SerialPort(const std::string& path, int baud);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // Waits up to `timeout_s` for bytes and appends what is there to `out`. Closed: the other
  // end hung up or the device vanished (USB unplugged); every later call says Closed too.
  ReadResult read(std::vector<std::uint8_t>& out, double timeout_s);
  // Writes all bytes within `timeout_s`. False when the line is closed or stays full.
  bool write(std::span<const std::uint8_t> bytes, double timeout_s);
  // Drops unread input (stale bytes from before the handshake).
  void discard_input();

  bool closed() const { return fd_ < 0; }
  const std::string& path() const { return path_; }
  // true for a rate termios knows
  static bool valid_baud(long baud);

 private:
  void close_fd();
  std::string path_;
  int fd_ = -1;
};

}  // namespace calfree::serial
