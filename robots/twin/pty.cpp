#include <calfree/twin/pty.hpp>
#include <calfree/types.hpp>

#include <fcntl.h>
#include <pty.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace calfree::twin {

PtyLink::PtyLink(std::string link_path) : link_path_(std::move(link_path)) {
  char name[256] = {};
  termios t{};
  ::cfmakeraw(&t);
  ::cfsetspeed(&t, B115200);  // B0 would mean "hang up"
  if (::openpty(&master_, &slave_, name, &t, nullptr) != 0)
    throw BackendError(std::string("twin: openpty failed: ") + std::strerror(errno));
  slave_path_ = name;
  // raw on both ends: the slave must not echo the device's replies back into the device
  ::tcsetattr(slave_, TCSANOW, &t);
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  ::fcntl(master_, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave_, F_SETFD, FD_CLOEXEC);
  if (link_path_.empty()) return;
  struct stat st {};
  if (::lstat(link_path_.c_str(), &st) == 0) {
    if (!S_ISLNK(st.st_mode)) {
      const std::string path = link_path_;
      link_path_.clear();
      ::close(master_);
      ::close(slave_);
      throw BackendError("twin: " + path + " exists and is not a symlink; not replacing it");
    }
    ::unlink(link_path_.c_str());
  }
  if (::symlink(slave_path_.c_str(), link_path_.c_str()) != 0) {
    const std::string err = std::strerror(errno), path = link_path_;
    link_path_.clear();
    ::close(master_);
    ::close(slave_);
    throw BackendError("twin: cannot create the symlink " + path + ": " + err);
  }
}

PtyLink::~PtyLink() {
  if (!link_path_.empty()) {
    // only remove our own link: someone may have put another there since
    char target[256] = {};
    const ssize_t n = ::readlink(link_path_.c_str(), target, sizeof target - 1);
    if (n > 0 && slave_path_ == std::string(target, static_cast<std::size_t>(n)))
      ::unlink(link_path_.c_str());
  }
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
}

int PtyLink::release_master() {
  const int fd = master_;
  master_ = -1;
  return fd;
}

}  // namespace calfree::twin
