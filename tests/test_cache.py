"""The cache is shared by processes (pytest workers, Ray workers): what one writes, another never
reads half-written."""

import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

from roomenv.cache import publish_directory, staging_dir, write_file_atomically


def _tree_digest(directory: Path) -> dict[str, str]:
    return {p.relative_to(directory).as_posix(): hashlib.sha1(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_two_processes_generating_one_house_at_once(tmp_path):
    """Both processes get the complete house, byte for byte the one a single process writes, and no
    staging directory is left behind."""
    script = ("import sys; from pathlib import Path; from roomenv.scene.builtin import ensure_house; "
              "d = ensure_house(7, Path(sys.argv[1])); print(d, (d / 'COMPLETE').is_file())")
    shared = tmp_path / "shared"
    workers = [subprocess.Popen([sys.executable, "-c", script, str(shared)], stdout=subprocess.PIPE, text=True)
               for _ in range(2)]
    outputs = [w.communicate(timeout=300)[0].split() for w in workers]
    assert [w.returncode for w in workers] == [0, 0]
    assert outputs == [[str(shared / "procedural_000007"), "True"]] * 2
    assert sorted(p.name for p in shared.iterdir()) == ["procedural_000007"]

    from roomenv.scene.builtin import ensure_house

    alone = ensure_house(7, tmp_path / "alone")
    assert _tree_digest(shared / "procedural_000007") == _tree_digest(alone)


def test_a_house_appears_in_the_cache_only_once_written(tmp_path, monkeypatch):
    """While the files are written, the house's directory does not exist: a process that shares the
    cache either finds no house (and generates it) or a complete one."""
    import roomenv.scene.builtin as builtin
    from roomenv.scene.builtin import ensure_house, house_dir

    final = house_dir(5, tmp_path)
    written = builtin.write_generated
    seen = []

    def write_and_look(house, out_dir):
        directory = written(house, out_dir)
        seen.append((directory != final, final.exists()))
        return directory

    monkeypatch.setattr(builtin, "write_generated", write_and_look)
    assert ensure_house(5, tmp_path) == final and (final / "COMPLETE").is_file()
    assert seen == [(True, False)]
    assert ensure_house(5, tmp_path) == final and len(seen) == 1   # found complete: not written again


def test_publish_keeps_a_complete_directory_and_replaces_an_incomplete_one(tmp_path):
    def complete(path: Path) -> bool:
        return (path / "DONE").is_file()

    target = tmp_path / "house"
    target.mkdir()
    (target / "half.txt").write_text("crashed here")   # an earlier crash's leftovers
    with staging_dir(target) as staging:
        (staging / "DONE").write_text("first")
        publish_directory(staging, target, complete)
    assert sorted(p.name for p in target.iterdir()) == ["DONE"] and (target / "DONE").read_text() == "first"

    with staging_dir(target) as staging:   # another process finished it first: its copy stays
        (staging / "DONE").write_text("second")
        publish_directory(staging, target, complete)
    assert (target / "DONE").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house"]   # staging directories are removed


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "views.npz"
    path.write_bytes(b"old")

    def fail(out):
        out.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_file_atomically(path, fail)
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["views.npz"]
    write_file_atomically(path, lambda out: out.write(b"new"))
    assert path.read_bytes() == b"new" and sorted(p.name for p in tmp_path.iterdir()) == ["views.npz"]
