#pragma once
// The one writer of every file the project writes (result files, study outputs, reference
// energies): whole or not at all, and never over something that is not a regular file
// (docs/output-files.md).
//
//  - A target that exists and is not a regular file (a device such as /dev/full, a FIFO, a
//    directory, a socket) is refused: OutputError::Kind::BadTarget, nothing touched.
//  - A symbolic link is followed (every level) and its final target replaced, atomically, by a
//    temporary file written beside that target: the link stays a link. A dangling link creates
//    its target, as `cat > link` would.
//  - The content goes to a new temporary file in the target's folder (O_EXCL, mode of the file it
//    replaces, else 0666 less the umask), is flushed with fsync, renamed over the target, and the
//    folder is fsynced. A failed write (a full disk, a size limit), fsync or rename removes the
//    temporary file, leaves the previous file as it was and throws OutputError::Kind::WriteFailed.
#include <stdexcept>
#include <string>
#include <string_view>

namespace iss {

class OutputError : public std::runtime_error {
 public:
  enum class Kind {
    BadTarget,    // the path names something that must not be replaced, or a folder that is not there
    WriteFailed,  // the write, fsync or rename failed (a full disk, an I/O error): nothing replaced
  };
  OutputError(Kind kind, const std::string& path, const std::string& reason);
  Kind kind() const { return kind_; }
  const std::string& path() const { return path_; }

 private:
  Kind kind_;
  std::string path_;
};

// Throws OutputError::Kind::BadTarget when `path` could not be written by write_output_file:
// it exists (after following links) and is not a regular file, or its folder does not exist.
// Commands call it before the work whose output it receives, so a bad --out is refused at once.
void check_output_target(const std::string& path);

// Writes `content` to `path` as described above. Throws OutputError.
void write_output_file(const std::string& path, std::string_view content);

}  // namespace iss
