// Atomic file output: write to a temporary file in the target's directory, then rename it over the
// target. A reader (or a crash) never sees a half-written file, and a failed run leaves an earlier
// output byte-identical. Every writer in bimloc goes through here.
#pragma once

#include <string>
#include <string_view>

namespace bimloc::core {

// One output file being written. The temporary file is PATH.tmp-XXXXXXXX, created exclusively with
// the usual umask permissions (not mkstemp's 0600); commit() flushes it to disk and renames it over
// PATH; destroying an uncommitted AtomicFile removes the temporary file. Errors throw
// std::runtime_error("PATH: what went wrong (system reason)").
class AtomicFile {
 public:
  // temp_suffix ends the temporary name, for writers that go by the extension (".gpkg").
  explicit AtomicFile(std::string path, const std::string& temp_suffix = "");
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view bytes);
  // For writers that open the file themselves (GDAL, SQLite): the temporary file's name. The file
  // exists and is empty; such a writer may delete and recreate it before commit().
  const std::string& temp_path() const { return temp_; }
  const std::string& path() const { return path_; }
  void commit();

 private:
  std::string path_, temp_;
  int fd_ = -1;
  bool committed_ = false;
};

// The whole of `content` into PATH through AtomicFile.
void write_file_atomic(const std::string& path, std::string_view content);

// The whole file as bytes. Throws std::runtime_error("PATH: cannot open (reason)").
std::string read_file(const std::string& path);

}  // namespace bimloc::core
