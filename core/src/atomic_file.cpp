#include "bimloc/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>

namespace bimloc::core {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw std::runtime_error(path + ": " + what + " (" + std::strerror(err) + ")");
}

}  // namespace

AtomicFile::AtomicFile(std::string path, const std::string& temp_suffix) : path_(std::move(path)) {
  std::random_device entropy;
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    char suffix[24];
    std::snprintf(suffix, sizeof suffix, ".tmp-%08x", static_cast<unsigned>(entropy()));
    temp_ = path_ + suffix + temp_suffix;
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0 && errno != EEXIST) fail(path_, "cannot create a temporary file beside it", errno);
  }
  if (fd_ < 0) throw std::runtime_error(path_ + ": cannot create a temporary file beside it");
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temp_.c_str());
}

void AtomicFile::write(std::string_view bytes) {
  const char* data = bytes.data();
  std::size_t size = bytes.size();
  while (size > 0) {
    const ssize_t w = ::write(fd_, data, size);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail(path_, "cannot write", errno);
    }
    data += w;
    size -= static_cast<std::size_t>(w);
  }
}

void AtomicFile::commit() {
  if (committed_) return;
  // A writer that replaced the temporary file (GDAL, SQLite) wrote through its own descriptor.
  struct stat st_fd {};
  struct stat st_path {};
  const bool replaced = ::fstat(fd_, &st_fd) == 0 && ::stat(temp_.c_str(), &st_path) == 0 &&
                        (st_fd.st_ino != st_path.st_ino || st_fd.st_dev != st_path.st_dev);
  if (!replaced && ::fsync(fd_) != 0) fail(path_, "cannot write", errno);
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) fail(path_, "cannot write", errno);
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) fail(path_, "cannot rename the temporary file into place", errno);
  committed_ = true;
}

void write_file_atomic(const std::string& path, std::string_view content) {
  AtomicFile file(path);
  file.write(content);
  file.commit();
}

std::string read_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    throw std::runtime_error(path + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw std::runtime_error(path + ": read error");
  return bytes;
}

}  // namespace bimloc::core
