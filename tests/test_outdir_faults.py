"""Output-directory faults: a read-only directory, a parent that is a file, a full disk.

Each must end in one clear line and a non-zero exit, leave no folder that
looks complete and leave what was already there untouched. Root ignores
file modes, so as root a read-only directory is a tmpfs remounted
read-only; a full disk is always a small tmpfs filled to the last page
(both need ``mount``; without it those tests are skipped).
"""
import contextlib
import errno
import hashlib
import json
import os
import signal
import shutil
import subprocess
import sys

import pytest

from srmgen import runfolder
from srmgen.generate import generate

IS_ROOT = os.geteuid() == 0


def cli(args, cwd):
    return subprocess.run([sys.executable, "-m", "srmgen.cli", *args], capture_output=True, text=True, cwd=cwd)


def one_line_error(result, *needles):
    assert result.returncode != 0
    assert "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("srmgen: error: "), result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def snapshot(root):
    """Every path below ``root`` with its content hash (directories as None)."""
    return {str(p.relative_to(root)): None if p.is_dir() else hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*"))}


@contextlib.contextmanager
def tmpfs(path, size):
    path.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield path
    finally:
        if subprocess.run(["umount", str(path)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


@pytest.fixture
def read_only(tmp_path):
    """``(directory holding keep.txt, spoil)``: ``spoil()`` makes everything below it read-only."""
    if not IS_ROOT:
        root = tmp_path / "ro"
        root.mkdir()
        (root / "keep.txt").write_text("kept\n")
        dirs = [root]

        def lock():
            dirs[:] = [root, *(p for p in root.rglob("*") if p.is_dir())]
            for d in dirs:
                d.chmod(0o555)

        yield root, lock
        for d in dirs:
            d.chmod(0o755)
        return
    with tmpfs(tmp_path / "ro", "4m") as root:
        (root / "keep.txt").write_text("kept\n")
        yield root, lambda: subprocess.run(["mount", "-o", "remount,ro", str(root)], check=True)


@pytest.fixture
def full(tmp_path):
    """``(directory holding keep.txt, spoil)``: ``spoil()`` uses up its filesystem's last free page."""
    with tmpfs(tmp_path / "full", "1m") as root:
        (root / "keep.txt").write_text("kept\n")

        def fill():
            fd = os.open(root / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
            try:
                while True:
                    os.write(fd, b"\0" * 65536)
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
            finally:
                os.close(fd)

        yield root, fill


FAULTS = [("read_only", "Read-only file system" if IS_ROOT else "Permission denied"),
          ("full", "No space left on device")]


@pytest.mark.parametrize("fault, cause", FAULTS)
def test_generate_into_an_unwritable_directory(request, repo, fault, cause):
    root, spoil = request.getfixturevalue(fault)
    spoil()
    before = snapshot(root)
    result = cli(["generate", str(repo / "decks" / "smoke.toml"), "--out", str(root / "case")], root)
    one_line_error(result, "--out", cause)
    assert snapshot(root) == before                    # no staging folder left behind


def test_generate_below_a_file_instead_of_a_directory(tmp_path, repo):
    (tmp_path / "runs").write_text("a file, not a folder\n")
    before = snapshot(tmp_path)
    result = cli(["generate", str(repo / "decks" / "smoke.toml"), "--out", str(tmp_path / "runs" / "case")],
                 tmp_path)
    one_line_error(result, "--out", "runs")
    assert snapshot(tmp_path) == before


@pytest.mark.liggghts
@pytest.mark.parametrize("fault, cause", FAULTS)
def test_run_a_case_from_an_unwritable_directory(request, repo, fault, cause):
    root, spoil = request.getfixturevalue(fault)
    spoil()
    before = snapshot(root)
    one_line_error(cli(["run", str(repo / "decks" / "smoke.toml"), "--quiet"], root), "--out", cause)
    after = snapshot(root)
    # on a full disk runs/ itself may be made before the first file is refused; it stays empty
    assert set(after) - set(before) <= {"runs"} and {k: after[k] for k in before} == before


@pytest.mark.liggghts
@pytest.mark.parametrize("fault, cause", FAULTS)
def test_run_a_generated_folder_that_became_unwritable(request, repo, fault, cause):
    root, spoil = request.getfixturevalue(fault)
    folder = generate(repo / "decks" / "smoke.toml", out=root / "case")
    spoil()
    before = snapshot(root)
    one_line_error(cli(["run", str(folder), "--quiet"], root), "run folder", "manifest.json", cause)
    assert snapshot(root) == before                    # no temporary manifest left behind
    assert runfolder.status(folder)["status"] == "generated"      # never started, still runnable


@pytest.mark.liggghts
def test_a_disk_that_fills_while_liggghts_runs(tmp_path, repo):
    with tmpfs(tmp_path / "small", "300k") as root:
        folder = generate(repo / "decks" / "smoke.toml", out=root / "case")
        try:
            result = cli(["run", str(folder), "--np", "1", "--quiet"], root)
        finally:
            pgid = json.loads((folder / "status.json").read_text()).get("liggghts_pgid")
            outlived = liggghts_alive(pgid)
            with contextlib.suppress(ProcessLookupError, TypeError):
                os.killpg(pgid, signal.SIGKILL)
        one_line_error(result, "No space left on device")
        assert runfolder.status(folder)["status"] != "complete"
        assert not outlived, "LIGGGHTS kept running after srmgen run ended"


def liggghts_alive(pgid) -> bool:
    if pgid is None:
        return False
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.liggghts
def test_post_on_a_full_disk_leaves_the_folder_as_it_was(smoke_run, tmp_path):
    """A disk that fills while the pictures are drawn: one line, and no half-written report/ or metrics.json."""
    with tmpfs(tmp_path / "small", "8m") as root:
        folder = root / "run"
        shutil.copytree(smoke_run, folder, ignore=shutil.ignore_patterns("restart", "report", "metrics.json"))
        fd = os.open(root / "filler", os.O_WRONLY | os.O_CREAT | os.O_APPEND)
        try:
            while True:
                os.write(fd, b"\0" * 65536)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
        finally:
            os.close(fd)
        # room for the first pictures, not for all of them
        os.truncate(root / "filler", os.path.getsize(root / "filler") - 300_000)
        before = snapshot(folder)
        one_line_error(cli(["post", str(folder)], root), "No space left on device")
        assert snapshot(folder) == before
