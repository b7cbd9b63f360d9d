#include "bimloc/core/atomic_file.h"

#include <sys/stat.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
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

// Read without read_file, which would make the file an input of this process (and so protected).
std::string contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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

TEST(AtomicFile, AnInputOfTheRunIsNeverReplaced) {
  const fs::path d = fresh_dir("bimloc_core_atomic_input");
  const std::string model = (d / "model.gml").string();
  write_file_atomic(model, "<CityModel/>");
  protect_inputs(true);                         // as the CLI runs
  EXPECT_EQ(read_file(model), "<CityModel/>");  // read: now an input of this run
  EXPECT_THROW(write_file_atomic(model, "lights"), std::runtime_error);
  EXPECT_EQ(read_file(model), "<CityModel/>");
  EXPECT_EQ(entries(d), 1u) << "a temporary file was left behind";
  protect_inputs(false);  // a library user may rewrite what it read
  write_file_atomic(model, "rewritten");
  EXPECT_EQ(read_file(model), "rewritten");
}

TEST(AtomicFile, LinksAreWrittenThroughAndDevicesRefused) {
  const fs::path d = fresh_dir("bimloc_core_atomic_link");
  fs::create_symlink("real.pcd", d / "link.pcd");
  write_file_atomic((d / "link.pcd").string(), "points");
  EXPECT_TRUE(fs::is_symlink(d / "link.pcd"));
  EXPECT_EQ(read_file((d / "real.pcd").string()), "points");
  // /dev/null is a character device: renaming over it would put a regular file in its place.
  EXPECT_THROW(AtomicFile("/dev/null"), std::runtime_error);
  const std::string long_name = (d / (std::string(250, 'a') + ".pcd")).string();  // 254 bytes: legal
  write_file_atomic(long_name, "x");
  EXPECT_EQ(read_file(long_name), "x");
}

TEST(AtomicFile, AFifoIsNotReadAsAFile) {
  const fs::path d = fresh_dir("bimloc_core_atomic_fifo");
  const std::string fifo = (d / "in.gml").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(read_file(fifo), std::runtime_error) << "opening a FIFO for reading blocks until a writer comes";
  EXPECT_THROW(require_regular_file(d.string()), std::runtime_error);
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
  EXPECT_EQ(contents(a), "earlier a");
  EXPECT_EQ(contents(b), "earlier b");
  EXPECT_EQ(entries(d), 2u) << "a temporary file was left behind";
  {
    OutputSet twice;
    twice.add_content(a, "new a");
    EXPECT_THROW(twice.add_content(d.string() + "/./a.geojson", "a CSV"), std::runtime_error)
        << "one file, two outputs";
  }
  OutputSet set;
  set.add_content(a, "new a");
  set.add_content(b, "new b");
  set.commit();
  EXPECT_EQ(contents(a), "new a");
  EXPECT_EQ(contents(b), "new b");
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
