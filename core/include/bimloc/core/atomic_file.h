// Atomic file output: write to a temporary file in the target's directory, then rename it over the
// target. A reader (or a crash) never sees a half-written file, and a failed run leaves an earlier
// output byte-identical. Every writer in bimloc goes through here.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace bimloc::core {

// One output file being written. The temporary file is PATH.tmp-XXXXXXXX (a shortened name when that
// would pass the 255-byte limit of a file name), created exclusively with the usual umask permissions
// (not mkstemp's 0600); commit() flushes it to disk and renames it over PATH; destroying an
// uncommitted AtomicFile removes the temporary file. A PATH that is a symbolic link is written through
// (the link stays); one that is a directory, a device or a FIFO is refused up front, and one that is
// an input of this run (note_input) at commit. Errors throw std::runtime_error("PATH: what went wrong
// (system reason)").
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
  // Flushes the temporary file to disk and closes it; the target is not touched yet.
  void finish();
  // Throws when the target is an input of this run.
  void check_target() const;
  // finish(), then the rename over PATH.
  void commit();

 private:
  std::string path_, temp_;
  int fd_ = -1;
  bool committed_ = false;
};

// The output files of one run, committed together: every file is written and flushed under its
// temporary name, and only then are they renamed into place, one after the other. A run that fails
// before commit() (an exception, a later file that cannot be written) leaves every earlier output
// byte-identical and no temporary file behind.
class OutputSet {
 public:
  // A new member; the reference stays valid for the set's lifetime.
  AtomicFile& add(std::string path, const std::string& temp_suffix = "");
  // A member holding `content`.
  void add_content(std::string path, std::string_view content);
  void commit();
  bool empty() const { return files_.empty(); }

 private:
  std::vector<std::unique_ptr<AtomicFile>> files_;
};

// A directory output (a run directory of frames, a walk of images): built in a sibling staging
// directory TARGET.tmp-XXXXXXXX and swapped in as a whole by commit(), so that a run failing half-way
// leaves the earlier directory byte-identical, and a new run never leaves stale files of an older one.
// An existing TARGET is replaced only when it is empty or holds the marker file kOutputMarker that
// commit() writes (it names the writer): a directory of the user's own files is refused up front,
// never deleted. Errors throw std::runtime_error naming the directory and the reason.
class OutputDirectory {
 public:
  static constexpr const char* kOutputMarker = ".bimloc-output";

  // writer: what made the directory ("bimloc simulate"), written into the marker.
  OutputDirectory(const std::string& target, std::string writer);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;

  // Where the run writes its files until commit().
  const std::string& path() const { return staging_; }
  const std::string& target() const { return target_; }
  void commit();

 private:
  std::string target_, staging_, writer_;
  bool committed_ = false;
};

// The inputs of this run. With protection on, readers note every file they read (read_file and
// require_regular_file do it) and an AtomicFile refuses, at commit, to replace one of them: `-o`
// naming an input is an error, not a silent loss of the input. The CLI turns it on for each run; it is
// off by default, so that a program using the libraries may rewrite a file it read.
void protect_inputs(bool on);
void note_input(const std::string& path);
// Throws std::runtime_error unless PATH is a regular file: a directory cannot be read as one, and a
// FIFO or device would block the reader or never end. Notes PATH as an input.
void require_regular_file(const std::string& path);

// The whole of `content` into PATH through AtomicFile.
void write_file_atomic(const std::string& path, std::string_view content);

// The whole file as bytes. Throws std::runtime_error("PATH: cannot open (reason)").
std::string read_file(const std::string& path);

}  // namespace bimloc::core
