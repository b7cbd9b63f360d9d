#include "bimloc/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace bimloc::core {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const char* name) {
  const fs::path d = fs::temp_directory_path() / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::size_t entries(const fs::path& d) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(d), {}));
}

TEST(AtomicFile, WritesAndReplacesLeavingNoTemporary) {
  const fs::path d = fresh_dir("bimloc_core_atomic");
  const std::string p = (d / "out.txt").string();
  write_file_atomic(p, "first");
  write_file_atomic(p, "second");
  EXPECT_EQ(read_file(p), "second");
  EXPECT_EQ(entries(d), 1u);
}

TEST(AtomicFile, AnUncommittedFileLeavesTheEarlierOutputIntact) {
  const fs::path d = fresh_dir("bimloc_core_atomic_abort");
  const std::string p = (d / "out.txt").string();
  write_file_atomic(p, "earlier");
  {
    AtomicFile f(p);
    f.write("half of a new out");
    EXPECT_TRUE(fs::exists(f.temp_path()));
    // destroyed without commit(): a run that failed half way
  }
  EXPECT_EQ(read_file(p), "earlier");
  EXPECT_EQ(entries(d), 1u);
}

TEST(AtomicFile, AWriterThatReplacesTheTemporaryFileIsCommittedToo) {
  const fs::path d = fresh_dir("bimloc_core_atomic_ext");
  const std::string p = (d / "db.sqlite").string();
  AtomicFile f(p);
  fs::remove(f.temp_path());
  std::ofstream(f.temp_path()) << "written by another library";
  f.commit();
  EXPECT_EQ(read_file(p), "written by another library");
  EXPECT_EQ(entries(d), 1u);
}

TEST(AtomicFile, ErrorsNameThePathAndTheReason) {
  try {
    write_file_atomic("/nonexistent_dir_bimloc/x.txt", "x");
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("/nonexistent_dir_bimloc/x.txt: ", 0), 0u) << what;
    EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;
  }
  const fs::path d = fresh_dir("bimloc_core_atomic_dir");
  try {
    read_file(d.string());
    FAIL() << "a directory was read as a file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bimloc::core
