#include "iss/output_file.hpp"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace iss {

OutputError::OutputError(Kind kind, const std::string& path, const std::string& reason)
    : std::runtime_error(path + ": " + reason), kind_(kind), path_(path) {}

namespace {

constexpr int kMaxLinkDepth = 40;  // as the kernel's own limit on a chain of links (ELOOP)

std::string errno_text(int err) { return std::strerror(err); }

std::string file_type(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

std::string parent_of(const std::string& p) {
  const auto slash = p.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return p.substr(0, slash);
}

std::string base_of(const std::string& p) {
  const auto slash = p.find_last_of('/');
  return slash == std::string::npos ? p : p.substr(slash + 1);
}

// The file a write to `path` would replace: `path` itself, or the end of its chain of links.
struct Target {
  std::string path;  // after following links
  bool exists = false;
  struct stat st {};
};

Target resolve(const std::string& path) {
  if (path.empty()) throw OutputError(OutputError::Kind::BadTarget, path, "empty output path");
  if (path.back() == '/') throw OutputError(OutputError::Kind::BadTarget, path, "names a directory, not a file");
  Target t;
  t.path = path;
  for (int depth = 0;; ++depth) {
    if (::lstat(t.path.c_str(), &t.st) != 0) {
      const int err = errno;
      if (err == ENOENT) return t;  // a new file (or a dangling link's target)
      throw OutputError(OutputError::Kind::BadTarget, path,
                        (t.path == path ? std::string() : "its link target " + t.path + ": ") + errno_text(err));
    }
    if (!S_ISLNK(t.st.st_mode)) {
      t.exists = true;
      return t;
    }
    if (depth == kMaxLinkDepth)
      throw OutputError(OutputError::Kind::BadTarget, path, "too many levels of symbolic links");
    std::string buf(4096, '\0');
    const ssize_t n = ::readlink(t.path.c_str(), buf.data(), buf.size());
    if (n < 0 || static_cast<size_t>(n) >= buf.size())
      throw OutputError(OutputError::Kind::BadTarget, path, "cannot read the symbolic link " + t.path);
    buf.resize(static_cast<size_t>(n));
    t.path = buf.front() == '/' ? buf : parent_of(t.path) + "/" + buf;
  }
}

void check_target(const std::string& path, const Target& t) {
  const std::string via = t.path == path ? std::string() : " (the target of its symbolic link, " + t.path + ")";
  if (t.exists) {
    if (!S_ISREG(t.st.st_mode))
      throw OutputError(OutputError::Kind::BadTarget, path,
                        "is " + file_type(t.st.st_mode) + via + ", not a regular file; refusing to replace it");
    return;
  }
  struct stat dir {};
  const std::string folder = parent_of(t.path);
  if (::stat(folder.c_str(), &dir) != 0 || !S_ISDIR(dir.st_mode))
    throw OutputError(OutputError::Kind::BadTarget, path, "its folder " + folder + via + " does not exist");
}

// Removes the temporary file unless released: every failure path leaves nothing behind.
struct TemporaryFile {
  std::string path;
  int fd = -1;
  ~TemporaryFile() {
    if (fd >= 0) ::close(fd);
    if (!path.empty()) ::unlink(path.c_str());
  }
};

std::atomic<unsigned> temporary_counter{0};

}  // namespace

void check_output_target(const std::string& path) { check_target(path, resolve(path)); }

void write_output_file(const std::string& path, std::string_view content) {
  const Target target = resolve(path);
  check_target(path, target);
  auto fail = [&](const std::string& what, int err) {
    throw OutputError(OutputError::Kind::WriteFailed, path,
                      what + ": " + errno_text(err) + "; " +
                          (target.exists ? "the previous file is left as it was" : "no file was written"));
  };

  TemporaryFile tmp;
  tmp.path = parent_of(target.path) + "/." + base_of(target.path) + ".tmp-" + std::to_string(::getpid()) + "-" +
             std::to_string(temporary_counter++);
  tmp.fd = ::open(tmp.path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (tmp.fd < 0) {
    const int err = errno;
    tmp.path.clear();  // not ours: nothing to remove
    fail("cannot create a temporary file beside it", err);
  }
  // The replacement keeps the permissions of the file it replaces.
  if (target.exists && ::fchmod(tmp.fd, target.st.st_mode & 07777) != 0) fail("cannot set the file's mode", errno);
  for (size_t done = 0; done < content.size();) {
    const ssize_t n = ::write(tmp.fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed", errno);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(tmp.fd) != 0) fail("fsync failed", errno);
  const int fd = tmp.fd;
  tmp.fd = -1;
  if (::close(fd) != 0) fail("closing the temporary file failed", errno);

  // The target may have been swapped for something else since it was checked.
  const Target now = resolve(path);
  check_target(path, now);
  if (now.path != target.path)
    throw OutputError(OutputError::Kind::BadTarget, path, "its symbolic link changed while it was being written");
  if (::rename(tmp.path.c_str(), target.path.c_str()) != 0) fail("cannot rename the temporary file into place", errno);
  tmp.path.clear();

  // Make the new directory entry durable. A file system that cannot sync a folder says EINVAL.
  const int dir = ::open(parent_of(target.path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    const int rc = ::fsync(dir), err = errno;
    ::close(dir);
    if (rc != 0 && err != EINVAL)
      throw OutputError(OutputError::Kind::WriteFailed, path,
                        "written, but syncing its folder failed: " + errno_text(err) + "; the new file may not survive a crash");
  }
}

}  // namespace iss
