#include <calfree/twin/pty.hpp>
#include <calfree/types.hpp>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace calfree::twin {
namespace {

namespace fs = std::filesystem;

TEST(TwinPty, SymlinkPointsAtTheSlaveAndIsRemoved) {
  const fs::path link = fs::path(::testing::TempDir()) / "calfree-pty-test";
  {
    PtyLink pty(link.string());
    ASSERT_TRUE(fs::is_symlink(link));
    EXPECT_EQ(fs::read_symlink(link).string(), pty.slave_path());
    EXPECT_EQ(pty.path(), link.string());
    EXPECT_EQ(pty.slave_path().rfind("/dev/pts/", 0), 0u);
  }
  EXPECT_FALSE(fs::exists(fs::symlink_status(link)));
}

TEST(TwinPty, ReplacesAStaleSymlinkButNoFile) {
  const fs::path dir = fs::path(::testing::TempDir());
  const fs::path stale = dir / "calfree-pty-stale";
  fs::remove(stale);
  fs::create_symlink("/dev/pts/does-not-exist", stale);
  {
    PtyLink pty(stale.string());
    EXPECT_EQ(fs::read_symlink(stale).string(), pty.slave_path());
  }
  const fs::path file = dir / "calfree-pty-file";
  std::ofstream(file) << "keep me";
  EXPECT_THROW(PtyLink{file.string()}, BackendError);
  EXPECT_TRUE(fs::is_regular_file(file));
  fs::remove(file);
}

TEST(TwinPty, BytesPassRawBothWays) {
  PtyLink pty;
  const int host = ::open(pty.path().c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(host, 0);
  // bytes a cooked tty would eat or translate: CR, ^C, ^D, NUL, 0xFF
  const unsigned char msg[] = {0xA5, '\r', '\n', 0x03, 0x04, 0x00, 0xFF};
  ASSERT_EQ(::write(host, msg, sizeof msg), static_cast<ssize_t>(sizeof msg));
  unsigned char got[16] = {};
  std::size_t n = 0;
  for (int i = 0; i < 50 && n < sizeof msg; ++i) {
    pollfd p{pty.master_fd(), POLLIN, 0};
    ::poll(&p, 1, 20);
    const ssize_t k = ::read(pty.master_fd(), got + n, sizeof got - n);
    if (k > 0) n += static_cast<std::size_t>(k);
  }
  ASSERT_EQ(n, sizeof msg);
  EXPECT_EQ(0, std::memcmp(got, msg, sizeof msg));
  // and no echo came back to the host
  pollfd p{host, POLLIN, 0};
  EXPECT_EQ(::poll(&p, 1, 50), 0);
  ::close(host);
}

}  // namespace
}  // namespace calfree::twin
