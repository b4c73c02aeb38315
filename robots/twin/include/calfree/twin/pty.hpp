// PtyLink: a pseudo-terminal pair standing in for a serial cable. The twin serves the master
// side; the driver opens the slave device (/dev/pts/N), or the symlink to it at a path of your
// choice, exactly like a real port. Both sides are raw (no echo, no line editing).
//
// The link keeps a slave descriptor of its own open so the master does not read EIO while no
// driver is connected (DESIGN.md section 8); closing the master hangs the driver's side up.
#pragma once

#include <string>

namespace calfree::twin {

class PtyLink {
 public:
  // Opens the pair. A non-empty `link_path` gets a symlink to the slave device; a stale
  // symlink there is replaced, anything else there is an error. Throws BackendError.
  explicit PtyLink(std::string link_path = {});
  ~PtyLink();  // removes the symlink, closes what it still owns
  PtyLink(const PtyLink&) = delete;
  PtyLink& operator=(const PtyLink&) = delete;

  int master_fd() const { return master_; }
  // Hands the master over (to a SerialDevice, which closes it); -1 afterwards.
  int release_master();
  const std::string& slave_path() const { return slave_path_; }
  const std::string& link_path() const { return link_path_; }
  // What a driver opens: the symlink if there is one, else the slave device.
  const std::string& path() const { return link_path_.empty() ? slave_path_ : link_path_; }

 private:
  int master_ = -1;
  int slave_ = -1;
  std::string slave_path_;
  std::string link_path_;
};

}  // namespace calfree::twin
