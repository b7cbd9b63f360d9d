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

TEST(OutputSet, ALaterFileThatFailsLeavesEveryEarlierOutputIntact) {
  const fs::path d = fresh_dir("bimloc_core_output_set");
  const std::string a = (d / "a.geojson").string(), b = (d / "b.csv").string();
  write_file_atomic(a, "earlier a");
  write_file_atomic(b, "earlier b");
  try {
    OutputSet set;
    set.add_content(a, "new a");
    set.add_content(b, "new b");
    set.add_content("/nonexistent_dir_bimloc/c.gpkg", "new c");  // throws: the directory is missing
    set.commit();
    FAIL() << "a file in a missing directory was accepted";
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(read_file(a), "earlier a");
  EXPECT_EQ(read_file(b), "earlier b");
  EXPECT_EQ(entries(d), 2u) << "a temporary file was left behind";
  OutputSet set;
  set.add_content(a, "new a");
  set.add_content(b, "new b");
  set.commit();
  EXPECT_EQ(read_file(a), "new a");
  EXPECT_EQ(read_file(b), "new b");
  EXPECT_EQ(entries(d), 2u);
}

TEST(OutputDirectory, AFailedRunLeavesTheEarlierDirectoryAndANewRunLeavesNoStaleFile) {
  const fs::path d = fresh_dir("bimloc_core_output_dir");
  const std::string out = (d / "run").string();
  {
    OutputDirectory o(out, "test");
    for (int i = 0; i < 3; ++i) write_file_atomic(o.path() + "/frame_" + std::to_string(i), "old");
    o.commit();
  }
  EXPECT_EQ(entries(out), 4u) << "3 frames and the marker";
  {
    OutputDirectory o(out + "/", "test");  // a trailing slash names the same directory
    write_file_atomic(o.path() + "/frame_0", "half of a new run");
    EXPECT_EQ(read_file(out + "/frame_0"), "old");
    // destroyed without commit(): the run failed
  }
  EXPECT_EQ(read_file(out + "/frame_0"), "old");
  EXPECT_EQ(entries(d), 1u) << "the staging directory was left behind";
  {
    OutputDirectory o(out, "test");
    write_file_atomic(o.path() + "/frame_0", "new");
    o.commit();
  }
  EXPECT_EQ(read_file(out + "/frame_0"), "new");
  EXPECT_FALSE(fs::exists(out + "/frame_2")) << "a frame of the older, longer run is still there";
  EXPECT_EQ(entries(d), 1u);
}

TEST(OutputDirectory, ADirectoryOfOtherFilesIsRefusedNotReplaced) {
  const fs::path d = fresh_dir("bimloc_core_output_dir_user");
  write_file_atomic((d / "thesis.tex").string(), "a user's own file");
  try {
    OutputDirectory o(d.string(), "test");
    FAIL() << "a directory of the user's files was accepted as an output";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(d.string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_file((d / "thesis.tex").string()), "a user's own file");
  const fs::path empty = fresh_dir("bimloc_core_output_dir_empty");
  OutputDirectory o(empty.string(), "test");
  write_file_atomic(o.path() + "/x", "x");
  o.commit();
  EXPECT_EQ(read_file((empty / "x").string()), "x");
}

}  // namespace
}  // namespace bimloc::core
