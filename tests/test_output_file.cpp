// Output safety (issue 18, docs/output-files.md): the one writer replaces regular files whole or
// not at all, refuses devices, FIFOs, directories and sockets, writes through symbolic links, and
// reports a full disk without touching the previous file. The commands refuse a bad --out before
// solving. The really full file system is a small tmpfs mounted in a private mount namespace (needs
// root, as CI runs; elsewhere the test says it could not and passes, except under CI=true).
#include <catch2/catch.hpp>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sched.h>
#include <string>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.hpp"
#include "iss/output_file.hpp"
#include "source_tree.hpp"

using namespace iss;
using iss::test::iss_binary, iss::test::quoted, iss::test::slurp;
using iss::test::scene_path;
namespace fs = std::filesystem;

namespace {

struct ScratchDir {
  fs::path path;
  ScratchDir() {
    path = fs::temp_directory_path() / ("iss-output-" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
  // Every entry of the folder but those named: leftovers of a write (temporary files).
  std::vector<std::string> others(std::initializer_list<std::string> keep) const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(path))
      if (std::find(keep.begin(), keep.end(), e.path().filename().string()) == keep.end())
        out.push_back(e.path().filename().string());
    return out;
  }
};

void put(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

OutputError::Kind refusal(const std::string& path, const std::string& content = "new\n") {
  try {
    write_output_file(path, content);
  } catch (const OutputError& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find(path) != std::string::npos);  // the message names the path
    CHECK(e.path() == path);
    return e.kind();
  }
  FAIL("write_output_file(" << path << ") did not refuse");
  return OutputError::Kind::WriteFailed;
}

// Runs `body` in a child process and returns its exit code (what a child may do, like changing its
// file-size limit or its mounts, stays in the child). A signal is reported as 128 + signal.
template <class F>
int in_child(F body) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) ::_exit(body());
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Child exit codes of the failed-write checks.
constexpr int kRefusedAsExpected = 0, kNotRefused = 10, kWrongKind = 11, kPreviousChanged = 12, kLeftovers = 13,
              kCannotSetUp = 77;

// Writes `size` bytes over `dir/r.json`, which holds "previous", and must fail with WriteFailed,
// leave "previous" and nothing else behind.
int failed_write_check(const std::string& dir, size_t size) {
  const std::string path = dir + "/r.json";
  bool refused = false;
  try {
    write_output_file(path, std::string(size, 'x'));
  } catch (const OutputError& e) {
    if (e.kind() != OutputError::Kind::WriteFailed) return kWrongKind;
    refused = true;
  }
  if (!refused) return kNotRefused;
  if (slurp(path) != "previous") return kPreviousChanged;
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) (void)e, ++entries;
  return entries == 1 ? kRefusedAsExpected : kLeftovers;
}

// Whether a really full file system can be made here: root may mount a tmpfs in a private mount
// namespace. Under CI=true it must be possible (CI runs as root): a skip there would hide the test.
bool can_mount_tmpfs() {
  const int rc = in_child([] {
    if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
      return kCannotSetUp;
    const std::string dir = fs::temp_directory_path() / ("iss-mount-probe-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const bool ok = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=16k") == 0;
    if (ok) ::umount(dir.c_str());
    fs::remove(dir);
    return ok ? 0 : kCannotSetUp;
  });
  if (rc != 0) {
    if (std::getenv("CI")) FAIL("CI=true but a tmpfs cannot be mounted here (not root?): the full-disk test would not run");
    WARN("cannot mount a tmpfs here (needs root): the really-full file system check is skipped");
  }
  return rc == 0;
}

}  // namespace

TEST_CASE("write_output_file writes a new file and replaces a regular file whole, keeping its mode", "[output]") {
  ScratchDir d;
  write_output_file(d / "new.json", "first\n");
  CHECK(slurp(d / "new.json") == "first\n");
  ::chmod((d / "new.json").c_str(), 0640);
  write_output_file(d / "new.json", "second\n");
  CHECK(slurp(d / "new.json") == "second\n");
  struct stat st {};
  REQUIRE(::stat((d / "new.json").c_str(), &st) == 0);
  CHECK((st.st_mode & 07777) == 0640);
  write_output_file(d / "empty.json", "");
  CHECK(fs::file_size(d / "empty.json") == 0);
  CHECK(d.others({"new.json", "empty.json"}).empty());
}

TEST_CASE("write_output_file refuses devices, FIFOs, directories and sockets, and changes nothing", "[output]") {
  ScratchDir d;
  SECTION("/dev/full stays the device it is") {
    struct stat before {}, after {};
    REQUIRE(::stat("/dev/full", &before) == 0);
    REQUIRE(S_ISCHR(before.st_mode));
    CHECK(refusal("/dev/full") == OutputError::Kind::BadTarget);
    CHECK_THROWS_AS(check_output_target("/dev/full"), OutputError);
    REQUIRE(::stat("/dev/full", &after) == 0);
    CHECK(S_ISCHR(after.st_mode));
    CHECK(after.st_rdev == before.st_rdev);
    CHECK(after.st_ino == before.st_ino);
    CHECK(fs::is_empty("/dev") == false);
    for (const auto& e : fs::directory_iterator("/dev"))  // no temporary file left beside it
      CHECK(e.path().filename().string().rfind(".full.tmp-", 0) != 0);
  }
  SECTION("a FIFO") {
    REQUIRE(::mkfifo((d / "fifo").c_str(), 0600) == 0);
    CHECK(refusal(d / "fifo") == OutputError::Kind::BadTarget);
    CHECK(fs::is_fifo(d / "fifo"));
    CHECK(d.others({"fifo"}).empty());
  }
  SECTION("a directory, named with or without a final slash") {
    fs::create_directories(d / "folder");
    put(d / "folder/inside.txt", "kept");
    CHECK(refusal(d / "folder") == OutputError::Kind::BadTarget);
    CHECK(refusal(d / "folder/") == OutputError::Kind::BadTarget);
    CHECK(fs::is_directory(d / "folder"));
    CHECK(slurp(d / "folder/inside.txt") == "kept");
  }
  SECTION("a socket") {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    REQUIRE(fd >= 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    const std::string p = d / "sock";
    REQUIRE(p.size() < sizeof addr.sun_path);
    std::strcpy(addr.sun_path, p.c_str());
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
    CHECK(refusal(p) == OutputError::Kind::BadTarget);
    CHECK(fs::is_socket(p));
    ::close(fd);
  }
  SECTION("a folder that does not exist, and an empty path") {
    CHECK(refusal(d / "missing/r.json") == OutputError::Kind::BadTarget);
    CHECK(!fs::exists(d / "missing"));
    CHECK_THROWS_AS(write_output_file("", "x"), OutputError);
  }
}

TEST_CASE("write_output_file writes through symbolic links, atomically beside their target", "[output]") {
  ScratchDir d;
  fs::create_directories(d / "elsewhere");
  SECTION("a relative link into another folder stays a link; its target gets the content") {
    put(d / "elsewhere/target.json", "old");
    fs::create_symlink("elsewhere/target.json", d / "link.json");
    write_output_file(d / "link.json", "new");
    CHECK(fs::is_symlink(d / "link.json"));
    CHECK(fs::read_symlink(d / "link.json") == "elsewhere/target.json");
    CHECK(slurp(d / "elsewhere/target.json") == "new");
    CHECK(d.others({"link.json", "elsewhere"}).empty());
    CHECK(fs::directory_iterator(d / "elsewhere")->path().filename() == "target.json");
  }
  SECTION("a chain of links, absolute and relative") {
    put(d / "elsewhere/target.json", "old");
    fs::create_symlink(d / "elsewhere/target.json", d / "elsewhere/hop");
    fs::create_symlink("elsewhere/hop", d / "link.json");
    write_output_file(d / "link.json", "new");
    CHECK(fs::is_symlink(d / "link.json"));
    CHECK(fs::is_symlink(d / "elsewhere/hop"));
    CHECK(slurp(d / "elsewhere/target.json") == "new");
  }
  SECTION("a dangling link creates its target") {
    fs::create_symlink("elsewhere/new.json", d / "link.json");
    write_output_file(d / "link.json", "new");
    CHECK(fs::is_symlink(d / "link.json"));
    CHECK(slurp(d / "elsewhere/new.json") == "new");
  }
  SECTION("a link to a device, a link into a missing folder and a loop of links are refused") {
    fs::create_symlink("/dev/full", d / "to-device");
    CHECK(refusal(d / "to-device") == OutputError::Kind::BadTarget);
    CHECK(fs::is_character_file("/dev/full"));
    fs::create_symlink("nowhere/x.json", d / "to-missing");
    CHECK(refusal(d / "to-missing") == OutputError::Kind::BadTarget);
    fs::create_symlink("loop-b", d / "loop-a");
    fs::create_symlink("loop-a", d / "loop-b");
    CHECK(refusal(d / "loop-a") == OutputError::Kind::BadTarget);
    CHECK(fs::is_symlink(d / "loop-a"));
  }
}

TEST_CASE("a write that fails on the way leaves the previous file intact and no temporary file", "[output]") {
  ScratchDir d;
  SECTION("over the process's file-size limit (EFBIG)") {
    put(d / "r.json", "previous");
    const int rc = in_child([&] {
      std::signal(SIGXFSZ, SIG_IGN);  // the write then fails with EFBIG instead of killing the process
      rlimit lim{4096, 4096};
      if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) return kCannotSetUp;
      return failed_write_check(d.path.string(), 1 << 20);
    });
    CHECK(rc == kRefusedAsExpected);
  }
  SECTION("on a really full file system (a 64 kB tmpfs)") {
    if (!can_mount_tmpfs()) return;
    const std::string mnt = d / "full";
    fs::create_directories(mnt);
    const int rc = in_child([&] {
      if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
          ::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=64k") != 0)
        return kCannotSetUp;
      put(mnt + "/r.json", "previous");
      // A first file that fits, so the folder is known to be writable: the failure is the full disk.
      try {
        write_output_file(mnt + "/small.json", "fits");
      } catch (const OutputError&) {
        return kCannotSetUp;
      }
      fs::remove(mnt + "/small.json");
      return failed_write_check(mnt, 1 << 20);
    });
    CHECK(rc == kRefusedAsExpected);
  }
}

namespace {

int run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  REQUIRE(rc != -1);
  REQUIRE(WIFEXITED(rc));
  return WEXITSTATUS(rc);
}

const std::string kScene = scene_path("single-strand");

}  // namespace

TEST_CASE("iss solve refuses a bad --out before solving, and reports a full disk with exit code 3", "[output][cli]") {
  ScratchDir d;
  const std::string iss = quoted(iss_binary());
  SECTION("/dev/full: exit code 2, the message names it, the device is left alone") {
    const int rc = run(iss + " solve " + quoted(kScene) + " --solver newton --out /dev/full >" + quoted(d / "out") +
                       " 2>" + quoted(d / "err"));
    CHECK(rc == 2);
    CHECK(fs::is_character_file("/dev/full"));
    CHECK(slurp(d / "err").find("/dev/full") != std::string::npos);
    CHECK(slurp(d / "out").find("converged") == std::string::npos);  // refused before any stage ran
  }
  SECTION("a directory and a FIFO: exit code 2") {
    fs::create_directories(d / "folder");
    REQUIRE(::mkfifo((d / "fifo").c_str(), 0600) == 0);
    for (const std::string& target : {d / "folder", d / "fifo"}) {
      INFO(target);
      CHECK(run(iss + " solve " + quoted(kScene) + " --solver newton --out " + quoted(target) + " >/dev/null 2>&1") == 2);
    }
    CHECK(fs::is_directory(d / "folder"));
    CHECK(fs::is_fifo(d / "fifo"));
  }
  SECTION("reference-energies refuses /dev/full as --out before solving") {
    CHECK(run(iss + " reference-energies " + quoted(kScene) + " --out /dev/full >/dev/null 2>&1") == 2);
    CHECK(fs::is_character_file("/dev/full"));
  }
  SECTION("a full file system: exit code 3, the previous result intact") {
    if (!can_mount_tmpfs()) return;
    const std::string mnt = d / "full";
    fs::create_directories(mnt);
    // unshare -m: the mount lives and dies with this one shell.
    const int rc = run("unshare -m sh -c " +
                       quoted("mount -t tmpfs -o size=8k tmpfs " + quoted(mnt) + " && printf previous > " +
                              quoted(mnt + "/r.json") + " && " + iss + " solve " + quoted(kScene) +
                              " --solver newton --out " + quoted(mnt + "/r.json") + " >/dev/null 2>" +
                              quoted(d / "err") + "; rc=$?; cat " + quoted(mnt + "/r.json") + " > " +
                              quoted(d / "after") + "; ls -A " + quoted(mnt) + " > " + quoted(d / "entries") +
                              "; exit $rc"));
    CHECK(rc == 3);
    CHECK(slurp(d / "after") == "previous");
    CHECK(slurp(d / "entries") == "r.json\n");
    CHECK(slurp(d / "err").find("No space left on device") != std::string::npos);
  }
}

TEST_CASE("iss study refuses an output that is not a regular file before running anything", "[output][cli]") {
  ScratchDir d;
  put(d / "s.json", R"({"format": "iss-study/1", "name": "s", "scenes": [")" + kScene +
                        R"("], "solvers": ["newton"], "stages": "elastica"})");
  fs::create_directories(d / "out/s/runs.csv");  // a directory where runs.csv goes
  const int rc = run(quoted(iss_binary()) + " study " + quoted(d / "s.json") + " --out-root " + quoted(d / "out") +
                     " >/dev/null 2>" + quoted(d / "err"));
  CHECK(rc == 2);
  CHECK(slurp(d / "err").find("runs.csv") != std::string::npos);
  CHECK(fs::is_empty(d / "out/s/results"));  // nothing was solved
}
