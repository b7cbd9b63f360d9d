#include "bimloc/core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <random>
#include <stdexcept>

namespace bimloc::core {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw std::runtime_error(path + ": " + what + " (" + std::strerror(err) + ")");
}

}  // namespace

AtomicFile::AtomicFile(std::string path, const std::string& temp_suffix) : path_(std::move(path)) {
  // A symbolic link is written through: the file it names is replaced, the link stays.
  struct stat st {};
  for (int hops = 0; hops < 40 && ::lstat(path_.c_str(), &st) == 0 && S_ISLNK(st.st_mode); ++hops) {
    std::error_code ec;
    const std::filesystem::path link = std::filesystem::read_symlink(path_, ec);
    if (ec) break;
    path_ = (link.is_absolute() ? link : std::filesystem::path(path_).parent_path() / link).string();
  }
  // Refused before anything is computed or written: rename() would replace the directory entry of a
  // device or FIFO with a regular file, and cannot replace a directory.
  if (::stat(path_.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw std::runtime_error(path_ + ": is a directory; give a file name for the output");
    if (!S_ISREG(st.st_mode))
      throw std::runtime_error(path_ + ": is a device, FIFO or socket, not a file; bimloc writes regular files only");
  }
  // PATH.tmp-XXXXXXXX beside the target; a long file name is shortened so the temporary name fits.
  const std::filesystem::path target(path_);
  std::string stem = target.filename().string();
  const std::size_t room = 255 - 14 - temp_suffix.size();
  if (stem.size() > room) stem = stem.substr(0, room);
  const std::string base = (target.parent_path() / stem).string();
  std::random_device entropy;
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    char suffix[24];
    std::snprintf(suffix, sizeof suffix, ".tmp-%08x", static_cast<unsigned>(entropy()));
    temp_ = base + suffix + temp_suffix;
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0 && errno != EEXIST) fail(path_, "cannot create a temporary file beside it", errno);
  }
  if (fd_ < 0) throw std::runtime_error(path_ + ": cannot create a temporary file beside it");
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) {
    ::unlink(temp_.c_str());
    // A database library writing into the temporary file (SQLite, through GDAL's GeoPackage driver)
    // keeps its rollback journal or write-ahead log beside it; an interrupted write leaves them.
    for (const char* side : {"-journal", "-wal", "-shm"}) ::unlink((temp_ + side).c_str());
  }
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

void AtomicFile::finish() {
  if (committed_ || fd_ < 0) return;
  // A writer that replaced the temporary file (GDAL, SQLite) wrote through its own descriptor.
  struct stat st_fd {};
  struct stat st_path {};
  const bool replaced = ::fstat(fd_, &st_fd) == 0 && ::stat(temp_.c_str(), &st_path) == 0 &&
                        (st_fd.st_ino != st_path.st_ino || st_fd.st_dev != st_path.st_dev);
  if (!replaced && ::fsync(fd_) != 0) fail(path_, "cannot write", errno);
  const int closed = ::close(fd_);
  fd_ = -1;
  if (closed != 0) fail(path_, "cannot write", errno);
}

namespace {

struct FileId {
  dev_t dev;
  ino_t ino;
  bool operator<(const FileId& o) const { return dev != o.dev ? dev < o.dev : ino < o.ino; }
};

std::atomic<bool> protecting{false};
std::mutex inputs_mutex;
std::map<FileId, std::string>& inputs() {
  static std::map<FileId, std::string> noted;
  return noted;
}

}  // namespace

void protect_inputs(bool on) {
  protecting = on;
  if (!on) {
    const std::lock_guard<std::mutex> lock(inputs_mutex);
    inputs().clear();
  }
}

void note_input(const std::string& path) {
  if (!protecting) return;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(inputs_mutex);
  inputs().emplace(FileId{st.st_dev, st.st_ino}, path);
}

void require_regular_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, "cannot open", errno);
  if (S_ISDIR(st.st_mode)) throw std::runtime_error(path + ": is a directory, not a file");
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(path + ": is a FIFO, device or socket, not a regular file");
  note_input(path);
}

void AtomicFile::check_target() const {
  if (!protecting) return;
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) return;
  const std::lock_guard<std::mutex> lock(inputs_mutex);
  const auto it = inputs().find(FileId{st.st_dev, st.st_ino});
  if (it != inputs().end())
    throw std::runtime_error(path_ + ": is an input of this run (" + it->second +
                             "); give the output another name (nothing was written)");
}

void AtomicFile::commit() {
  if (committed_) return;
  check_target();
  finish();
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) fail(path_, "cannot rename the temporary file into place", errno);
  committed_ = true;
}

AtomicFile& OutputSet::add(std::string path, const std::string& temp_suffix) {
  auto file = std::make_unique<AtomicFile>(std::move(path), temp_suffix);
  const std::filesystem::path p = std::filesystem::absolute(file->path()).lexically_normal();
  for (const auto& f : files_)
    if (std::filesystem::absolute(f->path()).lexically_normal() == p)
      throw std::runtime_error(file->path() + ": named for two outputs of the same run");
  files_.push_back(std::move(file));
  return *files_.back();
}

void OutputSet::add_content(std::string path, std::string_view content) { add(std::move(path)).write(content); }

void OutputSet::commit() {
  for (auto& f : files_) f->check_target();
  for (auto& f : files_) f->finish();
  for (auto& f : files_) f->commit();
}

namespace {

std::string normal_directory(const std::string& target) {
  std::filesystem::path p = std::filesystem::path(target).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.string();
}

bool holds_marker(const std::string& dir) {
  struct stat st {};
  return ::stat((std::filesystem::path(dir) / OutputDirectory::kOutputMarker).c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// Throws unless `dir` may be replaced: absent, or an empty directory, or one that bimloc wrote.
void check_replaceable(const std::string& dir) {
  std::error_code ec;
  const auto status = std::filesystem::symlink_status(dir, ec);
  if (ec || status.type() == std::filesystem::file_type::not_found) return;
  if (status.type() != std::filesystem::file_type::directory)
    throw std::runtime_error(dir + ": exists and is not a directory; give a directory for the output");
  if (std::filesystem::is_empty(dir, ec) || holds_marker(dir)) return;
  throw std::runtime_error(dir + ": is a directory with files that bimloc did not write (no " +
                           OutputDirectory::kOutputMarker +
                           "); it is not replaced: give a new or empty directory, or one an earlier bimloc run wrote");
}

}  // namespace

OutputDirectory::OutputDirectory(const std::string& target, std::string writer)
    : target_(normal_directory(target)), writer_(std::move(writer)) {
  if (target_.empty()) throw std::runtime_error("the output directory name is empty");
  check_replaceable(target_);
  const std::filesystem::path parent = std::filesystem::path(target_).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(parent, ec);
    if (ec) throw std::runtime_error(target_ + ": cannot create its parent directory (" + ec.message() + ")");
  }
  std::random_device entropy;
  for (int attempt = 0; attempt < 100 && staging_.empty(); ++attempt) {
    char suffix[24];
    std::snprintf(suffix, sizeof suffix, ".tmp-%08x", static_cast<unsigned>(entropy()));
    const std::string candidate = target_ + suffix;
    if (::mkdir(candidate.c_str(), 0777) == 0)
      staging_ = candidate;
    else if (errno != EEXIST)
      fail(target_, "cannot create a staging directory beside it", errno);
  }
  if (staging_.empty()) throw std::runtime_error(target_ + ": cannot create a staging directory beside it");
}

OutputDirectory::~OutputDirectory() {
  if (committed_) return;
  std::error_code ec;
  std::filesystem::remove_all(staging_, ec);
}

void OutputDirectory::commit() {
  if (committed_) return;
  write_file_atomic((std::filesystem::path(staging_) / kOutputMarker).string(), "written by " + writer_ + "\n");
  check_replaceable(target_);
  std::error_code ec;
  const bool exists = std::filesystem::exists(std::filesystem::symlink_status(target_, ec));
  if (!exists) {
    if (std::rename(staging_.c_str(), target_.c_str()) != 0)
      fail(target_, "cannot rename the staging directory into place", errno);
    committed_ = true;
    return;
  }
  // Swap the two directories in one step; the old one is then at the staging name.
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) fail(target_, "cannot swap the new output directory into place", errno);
    // A file system without the exchange: move the old one aside first.
    const std::string aside = staging_ + ".old";
    if (std::rename(target_.c_str(), aside.c_str()) != 0) fail(target_, "cannot move the earlier output aside", errno);
    if (std::rename(staging_.c_str(), target_.c_str()) != 0) {
      const int err = errno;
      std::rename(aside.c_str(), target_.c_str());
      fail(target_, "cannot rename the staging directory into place", err);
    }
    std::filesystem::remove_all(aside, ec);
  } else {
    std::filesystem::remove_all(staging_, ec);
  }
  committed_ = true;
}

void write_file_atomic(const std::string& path, std::string_view content) {
  AtomicFile file(path);
  file.write(content);
  file.commit();
}

std::string read_file(const std::string& path) {
  require_regular_file(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw std::runtime_error(path + ": read error");
  return bytes;
}

}  // namespace bimloc::core
