"""The Python side of the project's one writer (docs/output-files.md): every file a script writes
is written whole or not at all, never over a device, FIFO, directory or socket, and through a
symbolic link to its target (the link stays a link). Standard library only.

    from output_file import write_output_file, output_text, save_figure
    write_output_file("r.json", text)                      # str or bytes
    with output_text("report.md") as f:                     # written when the block ends without error
        f.write("...")
    save_figure(fig, "figures/x.png", dpi=120)             # matplotlib, format from the suffix

Failures raise OutputFileError (an OSError) with .kind "bad-target" (the path must not be
replaced: exit 2 in the scripts) or "write-failed" (a full disk, an I/O error: exit 3).
"""
import contextlib
import io
import itertools
import os
import stat

BAD_TARGET, WRITE_FAILED = "bad-target", "write-failed"
EXIT_CODE = {BAD_TARGET: 2, WRITE_FAILED: 3}
_MAX_LINK_DEPTH = 40
_counter = itertools.count()


class OutputFileError(OSError):
    def __init__(self, kind, path, reason):
        super().__init__("%s: %s" % (path, reason))
        self.kind, self.path, self.reason = kind, path, reason

    @property
    def exit_code(self):
        return EXIT_CODE[self.kind]


def _kind_of(mode):
    for test, name in [(stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")]:
        if test(mode):
            return name
    return "not a regular file"


def _resolve(path):
    """(final path after following links, its lstat result or None when it does not exist)."""
    path = os.fspath(path)
    if not path:
        raise OutputFileError(BAD_TARGET, path, "empty output path")
    if path.endswith("/"):
        raise OutputFileError(BAD_TARGET, path, "names a directory, not a file")
    p = path
    for _ in range(_MAX_LINK_DEPTH + 1):
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            return p, None
        except OSError as e:
            raise OutputFileError(BAD_TARGET, path, e.strerror)
        if not stat.S_ISLNK(st.st_mode):
            return p, st
        link = os.readlink(p)
        p = link if os.path.isabs(link) else os.path.join(os.path.dirname(p) or ".", link)
    raise OutputFileError(BAD_TARGET, path, "too many levels of symbolic links")


def _check(path, target, st):
    via = "" if target == os.fspath(path) else " (the target of its symbolic link, %s)" % target
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise OutputFileError(BAD_TARGET, path, "is %s%s, not a regular file; refusing to replace it"
                                  % (_kind_of(st.st_mode), via))
        return
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        raise OutputFileError(BAD_TARGET, path, "its folder %s%s does not exist" % (folder, via))


def check_output_target(path):
    """Raises OutputFileError(BAD_TARGET) when write_output_file(path, ...) would be refused."""
    target, st = _resolve(path)
    _check(path, target, st)


def write_output_file(path, data):
    """Writes data (str: UTF-8, or bytes) to path: a temporary file beside the (link-resolved)
    target, fsync, rename over it, fsync of the folder. Raises OutputFileError."""
    path = os.fspath(path)
    if isinstance(data, str):
        data = data.encode("utf-8")
    target, st = _resolve(path)
    _check(path, target, st)
    folder = os.path.dirname(target) or "."
    after = "the previous file is left as it was" if st is not None else "no file was written"
    tmp = os.path.join(folder, ".%s.tmp-%d-%d" % (os.path.basename(target), os.getpid(), next(_counter)))
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
    except OSError as e:
        raise OutputFileError(WRITE_FAILED, path, "cannot create a temporary file beside it: %s; %s" % (e.strerror, after))
    try:
        try:
            if st is not None:
                os.fchmod(fd, stat.S_IMODE(st.st_mode))
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        finally:
            os.close(fd)
        target_now, st_now = _resolve(path)
        _check(path, target_now, st_now)
        if target_now != target:
            raise OutputFileError(BAD_TARGET, path, "its symbolic link changed while it was being written")
        os.rename(tmp, target)
    except OutputFileError:
        _remove(tmp)
        raise
    except OSError as e:
        _remove(tmp)
        raise OutputFileError(WRITE_FAILED, path, "%s; %s" % (e.strerror or e, after))
    try:
        dfd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)
    except OSError as e:
        if e.errno != 22:  # EINVAL: the file system cannot sync a folder
            raise OutputFileError(WRITE_FAILED, path, "written, but syncing its folder failed: %s" % e.strerror)


def _remove(p):
    try:
        os.unlink(p)
    except OSError:
        pass


@contextlib.contextmanager
def output_text(path, newline=None):
    """A text stream whose content is written to path (write_output_file) when the block ends
    without an exception; nothing is written otherwise. newline="" as for csv files."""
    buf = io.StringIO(newline=newline)
    yield buf
    write_output_file(path, buf.getvalue())


def save_figure(fig, path, **kwargs):
    """fig.savefig into memory, then write_output_file (the format from the file's suffix)."""
    buf = io.BytesIO()
    fmt = os.path.splitext(os.fspath(path))[1].lstrip(".") or None
    fig.savefig(buf, format=fmt, **kwargs)
    write_output_file(path, buf.getvalue())
