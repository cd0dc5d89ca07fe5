#!/usr/bin/env python3
"""Tests of scripts/output_file.py (docs/output-files.md), standard library only; run by CTest.
The really full file system is a small tmpfs mounted in a private mount namespace (`unshare -m`,
needs root as in CI); without root the test says so and is skipped, except under CI=true."""
import os
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from output_file import (BAD_TARGET, WRITE_FAILED, OutputFileError, check_output_target,  # noqa: E402
                         output_text, write_output_file)


def read(p):
    with open(p, "rb") as f:
        return f.read()


class OutputFileTest(unittest.TestCase):
    def setUp(self):
        self.d = tempfile.mkdtemp(prefix="iss-output-py-")

    def tearDown(self):
        shutil.rmtree(self.d, ignore_errors=True)

    def p(self, *names):
        return os.path.join(self.d, *names)

    def refused(self, path, kind=BAD_TARGET):
        with self.assertRaises(OutputFileError) as cm:
            write_output_file(path, "new")
        self.assertEqual(cm.exception.kind, kind)
        self.assertIn(path, str(cm.exception))
        return cm.exception

    def test_new_and_replaced_files(self):
        write_output_file(self.p("a.txt"), "first")
        os.chmod(self.p("a.txt"), 0o640)
        write_output_file(self.p("a.txt"), b"second")
        self.assertEqual(read(self.p("a.txt")), b"second")
        self.assertEqual(stat.S_IMODE(os.stat(self.p("a.txt")).st_mode), 0o640)
        self.assertEqual(os.listdir(self.d), ["a.txt"])

    def test_output_text_writes_only_a_finished_block(self):
        with output_text(self.p("r.md")) as f:
            f.write("done\n")
        self.assertEqual(read(self.p("r.md")), b"done\n")
        with self.assertRaises(RuntimeError):
            with output_text(self.p("r.md")) as f:
                f.write("half")
                raise RuntimeError("interrupted")
        self.assertEqual(read(self.p("r.md")), b"done\n")

    def test_dev_full_is_refused_and_stays_a_device(self):
        before = os.stat("/dev/full")
        self.assertTrue(stat.S_ISCHR(before.st_mode))
        e = self.refused("/dev/full")
        self.assertEqual(e.exit_code, 2)
        after = os.stat("/dev/full")
        self.assertTrue(stat.S_ISCHR(after.st_mode))
        self.assertEqual((after.st_ino, after.st_rdev), (before.st_ino, before.st_rdev))
        self.assertFalse([n for n in os.listdir("/dev") if n.startswith(".full.tmp-")])

    def test_fifo_directory_socket_and_missing_folder_are_refused(self):
        os.mkfifo(self.p("fifo"))
        self.refused(self.p("fifo"))
        self.assertTrue(stat.S_ISFIFO(os.lstat(self.p("fifo")).st_mode))
        os.mkdir(self.p("folder"))
        self.refused(self.p("folder"))
        self.refused(self.p("folder") + "/")
        s = socket.socket(socket.AF_UNIX)
        s.bind(self.p("sock"))
        self.refused(self.p("sock"))
        s.close()
        self.refused(self.p("missing", "x.json"))
        self.assertFalse(os.path.exists(self.p("missing")))
        with self.assertRaises(OutputFileError):
            check_output_target(self.p("fifo"))

    def test_symbolic_links_are_written_through(self):
        os.mkdir(self.p("elsewhere"))
        with open(self.p("elsewhere", "t.json"), "w") as f:
            f.write("old")
        os.symlink("elsewhere/t.json", self.p("link.json"))
        write_output_file(self.p("link.json"), "new")
        self.assertTrue(os.path.islink(self.p("link.json")))
        self.assertEqual(read(self.p("elsewhere", "t.json")), b"new")
        self.assertEqual(sorted(os.listdir(self.d)), ["elsewhere", "link.json"])
        self.assertEqual(os.listdir(self.p("elsewhere")), ["t.json"])
        os.symlink("elsewhere/new.json", self.p("dangling"))
        write_output_file(self.p("dangling"), "made")
        self.assertEqual(read(self.p("elsewhere", "new.json")), b"made")
        os.symlink("/dev/full", self.p("to-device"))
        self.refused(self.p("to-device"))
        os.symlink("loop-b", self.p("loop-a"))
        os.symlink("loop-a", self.p("loop-b"))
        self.refused(self.p("loop-a"))

    def child(self, script, prefix=None):
        """Runs a Python snippet that writes 1 MB over DIR/r.json (holding "previous") and prints
        the outcome; prefix wraps the command (e.g. in a mount namespace)."""
        code = ("import os, signal, sys, resource; sys.path.insert(0, %r); from output_file import *\n%s\n"
                "try:\n    write_output_file(os.path.join(D, 'r.json'), 'x' * (1 << 20)); print('written')\n"
                "except OutputFileError as e:\n    print(e.kind, e.exit_code)\n"
                "print(open(os.path.join(D, 'r.json')).read(), sorted(os.listdir(D)))\n" % (HERE, script))
        cmd = [sys.executable, "-c", code]
        return subprocess.run((prefix or []) + cmd, capture_output=True, text=True, timeout=60)

    def test_write_over_the_file_size_limit_keeps_the_previous_file(self):
        with open(self.p("r.json"), "w") as f:
            f.write("previous")
        r = self.child("D = %r\nsignal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
                       "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))" % self.d)
        self.assertEqual(r.stdout.split("\n")[:2], ["%s 3" % WRITE_FAILED, "previous ['r.json']"], r.stderr)

    def test_really_full_file_system_keeps_the_previous_file(self):
        mnt = self.p("full")
        os.mkdir(mnt)
        probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=16k tmpfs '%s'" % mnt],
                               capture_output=True, text=True) if shutil.which("unshare") else None
        if probe is None or probe.returncode != 0:
            if os.environ.get("CI"):
                self.fail("CI=true but a tmpfs cannot be mounted here (not root?): %s" % (probe and probe.stderr))
            self.skipTest("cannot mount a tmpfs here (needs root): the really-full file system check is skipped")
        script = "D = %r\nopen(os.path.join(D, 'r.json'), 'w').write('previous')" % mnt
        # sh -c 'mount ... && exec "$0" "$@"' python3 -c CODE: the snippet runs inside the namespace.
        r = self.child(script, prefix=["unshare", "-m", "sh", "-c",
                                       "mount -t tmpfs -o size=64k tmpfs '%s' && exec \"$0\" \"$@\"" % mnt])
        self.assertEqual(r.stdout.split("\n")[:2], ["%s 3" % WRITE_FAILED, "previous ['r.json']"], r.stderr)


if __name__ == "__main__":
    unittest.main()
