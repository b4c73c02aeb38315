#include <calfree/serial/serial_port.hpp>
#include <calfree/types.hpp>

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace calfree::serial {
namespace {

speed_t to_speed(long baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    case 3000000:
      return B3000000;
    case 4000000:
      return B4000000;
    default:
      return B0;
  }
}

int to_ms(double s) { return s <= 0 ? 0 : static_cast<int>(std::ceil(s * 1000.0)); }

}  // namespace

bool SerialPort::valid_baud(long baud) { return to_speed(baud) != B0; }

SerialPort::SerialPort(const std::string& path, int baud) : path_(path) {
  const speed_t speed = to_speed(baud);
  if (speed == B0)
    throw std::invalid_argument("serial: unsupported baud rate " + std::to_string(baud));
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw BackendError("serial: cannot open " + path + ": " + std::strerror(errno));
  termios t{};
  if (::tcgetattr(fd_, &t) != 0) {
    const std::string err = std::strerror(errno);
    close_fd();
    throw BackendError("serial: " + path + " is not a terminal: " + err);
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;  // ignore modem lines, enable the receiver
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  // VMIN 1 with O_NONBLOCK: an empty line reads EAGAIN, and 0 means end of file (hang-up);
  // with VMIN 0 both would read 0. poll() does the waiting.
  t.c_cc[VMIN] = 1;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed);
  ::cfsetospeed(&t, speed);
  if (::tcsetattr(fd_, TCSANOW, &t) != 0) {
    const std::string err = std::strerror(errno);
    close_fd();
    throw BackendError("serial: cannot configure " + path + ": " + err);
  }
}

SerialPort::~SerialPort() { close_fd(); }

void SerialPort::close_fd() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

SerialPort::ReadResult SerialPort::read(std::vector<std::uint8_t>& out, double timeout_s) {
  if (fd_ < 0) return ReadResult::Closed;
  pollfd p{fd_, POLLIN, 0};
  int r;
  do r = ::poll(&p, 1, to_ms(timeout_s));
  while (r < 0 && errno == EINTR);
  if (r < 0) {
    close_fd();
    return ReadResult::Closed;
  }
  if (r == 0) return ReadResult::Timeout;
  // read what is there first: a hang-up may come right after the last bytes
  std::uint8_t buf[512];
  bool got = false;
  for (;;) {
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n > 0) {
      out.insert(out.end(), buf, buf + n);
      got = true;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    // a terminal reads 0 once drained (whatever VMIN says); 0 at once after poll() said
    // readable is end of file, EIO/ENXIO is a vanished device: the other side is gone
    if (n == 0 && got) break;
    close_fd();
    return got ? ReadResult::Data : ReadResult::Closed;
  }
  if (got) return ReadResult::Data;
  if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) {
    close_fd();
    return ReadResult::Closed;
  }
  return ReadResult::Timeout;
}

bool SerialPort::write(std::span<const std::uint8_t> bytes, double timeout_s) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + std::chrono::duration<double>(timeout_s);
  std::size_t done = 0;
  while (done < bytes.size()) {
    if (fd_ < 0) return false;
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const double left = std::chrono::duration<double>(deadline - clock::now()).count();
      if (left <= 0) return false;
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, to_ms(left)) > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
        close_fd();
        return false;
      }
      continue;
    }
    close_fd();  // EIO and friends: the line is gone
    return false;
  }
  return true;
}

void SerialPort::discard_input() {
  if (fd_ >= 0) ::tcflush(fd_, TCIFLUSH);
}

}  // namespace calfree::serial
