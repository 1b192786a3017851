"""Streaming readers on a multi-snapshot LIGGGHTS run of a periodic lattice."""
from __future__ import annotations

import numpy as np
import pytest

import post.readers as readers
from post.fabric import branch_vectors, contact_normals, find_contacts, satake_fabric
from post.geometry import lens_volume, sphere_volume
from post.macro import box_porosity
from post.metrics import snapshot_metrics
from post.readers import contact_table, iter_snapshots, last_snapshot

pytestmark = pytest.mark.liggghts      # every test here runs the LIGGGHTS binary

STEPS = 20
SPACING = 0.01


@pytest.fixture(scope="module")
def periodic_run(tmp_path_factory, run_deck):
    """6 x 6 x 6 simple cubic lattice, periodic in x and y, touching across the seams."""
    work = tmp_path_factory.mktemp("periodic")
    run_deck("post_lattice.in.j2", work, boundary="p p f", box=[0, 0.06, 0, 0.06, 0, 0.07], lattice="sc",
             spacing=SPACING, fill=[-0.0001, 0.0599, -0.0001, 0.0599, 0.005, 0.065], diameter=0.01001,
             skin=0.001, every=1, steps=STEPS)
    return work


def test_every_snapshot_is_read(periodic_run):
    snaps = list(iter_snapshots(periodic_run / "particles.dump"))
    assert [s.timestep for s in snaps] == list(range(STEPS + 1))
    first = snaps[0]
    assert list(first.data.columns) == ["id", "type", "x", "y", "z", "radius", "ix", "iy", "iz",
                                        "vx", "vy", "vz", "fx", "fy", "fz"]
    assert first.data["id"].dtype.kind == "i" and first.data["ix"].dtype.kind == "i"
    assert sorted(first.data["id"]) == list(range(1, 217))
    assert first.boundary == "pp pp ff"
    np.testing.assert_array_equal(first.periodic, [True, True, False])
    np.testing.assert_allclose(first.bounds, [[0, 0.06], [0, 0.06], [0, 0.07]])
    np.testing.assert_allclose(first.period, [0.06, 0.06, 0])


def test_chunk_boundaries_do_not_matter(periodic_run, monkeypatch):
    reference = list(iter_snapshots(periodic_run / "contacts.dump"))
    monkeypatch.setattr(readers, "_CHUNK_BYTES", 97)
    small = list(iter_snapshots(periodic_run / "contacts.dump"))
    assert len(small) == len(reference) == STEPS + 1
    for a, b in zip(reference, small):
        assert a.timestep == b.timestep
        assert a.data.equals(b.data)
    last = last_snapshot(periodic_run / "contacts.dump")
    assert last.timestep == STEPS and last.data.equals(reference[-1].data)


def test_last_snapshot_skips_a_truncated_tail(periodic_run, tmp_path):
    raw = (periodic_run / "particles.dump").read_bytes()
    cut = raw.rfind(b"ITEM: TIMESTEP") + 300  # inside the last snapshot's rows
    truncated = tmp_path / "truncated.dump"
    truncated.write_bytes(raw[:cut])
    assert last_snapshot(truncated).timestep == STEPS - 1
    with pytest.raises(EOFError):
        list(iter_snapshots(truncated))
    assert last_snapshot(periodic_run / "particles.dump").timestep == STEPS


def test_periodic_contacts_use_minimum_image(periodic_run):
    snap = last_snapshot(periodic_run / "particles.dump")
    contacts = contact_table(last_snapshot(periodic_run / "contacts.dump"))
    # 6*6*6 seam-crossing x and y contacts each, 6*6*5 in z.
    assert len(contacts) == 216 + 216 + 180
    assert set(contacts["periodic"]) == {0, 1}
    lengths = np.linalg.norm(branch_vectors(contacts, snap.period), axis=1)
    np.testing.assert_allclose(lengths, SPACING, rtol=1e-6)
    np.testing.assert_allclose(satake_fabric(contact_normals(contacts, snap.period)),
                               np.diag([216, 216, 180]) / 612, atol=1e-9)
    found = find_contacts(snap.data, period=snap.period, origin=snap.bounds[:, 0])
    key = lambda c: set(zip(np.minimum(c["id1"], c["id2"]), np.maximum(c["id1"], c["id2"])))  # noqa: E731
    assert key(found) == key(contacts)


def test_padded_columns_fall_back_to_the_whitespace_parser(periodic_run, tmp_path, run_deck):
    """A dump_modify format with padded columns parses to the same values."""
    run_deck("post_lattice.in.j2", tmp_path, boundary="p p f", box=[0, 0.06, 0, 0.06, 0, 0.07], lattice="sc",
             spacing=SPACING, fill=[-0.0001, 0.0599, -0.0001, 0.0599, 0.005, 0.065], diameter=0.01001,
             skin=0.001, every=1, steps=0,
             particle_format="%8d %3d" + " %14.8g" * 4 + " %4d" * 3 + " %14.6e" * 6)
    padded = last_snapshot(tmp_path / "particles.dump")
    assert b"  " in (tmp_path / "particles.dump").read_bytes()
    plain = next(iter_snapshots(periodic_run / "particles.dump"))
    a, b = padded.data.sort_values("id"), plain.data.sort_values("id")
    np.testing.assert_array_equal(a["id"], b["id"])
    np.testing.assert_allclose(a[["x", "y", "z", "radius"]], b[["x", "y", "z", "radius"]], rtol=1e-6)


def test_periodic_porosity_counts_images(periodic_run):
    """A box spanning the periodic cell in x, y: spheres cut by the seams count through their images."""
    d = 0.01001
    expected = 1 - (sphere_volume(d / 2) - 3 * lens_volume(d / 2, d / 2, SPACING)) / SPACING**3
    box = [0, 0.06, 0, 0.06, 0.0213, 0.0513]
    snap = last_snapshot(periodic_run / "particles.dump")
    contacts = contact_table(last_snapshot(periodic_run / "contacts.dump"))
    assert box_porosity(snap.data, box, contacts, snap.period, snap.bounds[:, 0]) == pytest.approx(expected, abs=1e-7)
    # Ignoring periodicity loses the halves of the seam spheres.
    assert box_porosity(snap.data, box, contacts) > expected + 0.05
    metrics = snapshot_metrics(periodic_run / "particles.dump", periodic_run / "contacts.dump", box=box)
    assert metrics["porosity"] == pytest.approx(expected, abs=1e-7)
    assert metrics["coordination_number"] == pytest.approx(2 * 612 / 216)


def test_full_precision_dump_reads_the_doubles_float_reads(tmp_path, run_deck):
    """A dump_modify format with 17 significant digits: every value is the double float() gives."""
    run_deck("post_lattice.in.j2", tmp_path, boundary="p p f", box=[0, 0.06, 0, 0.06, 0, 0.07], lattice="sc",
             spacing=SPACING, fill=[-0.0001, 0.0599, -0.0001, 0.0599, 0.005, 0.065], diameter=0.01001,
             skin=0.001, every=1, steps=2, particle_format="%d %d" + " %.17g" * 4 + " %d" * 3 + " %.17e" * 6)
    path = tmp_path / "particles.dump"
    snaps = list(iter_snapshots(path))
    assert [s.timestep for s in snaps] == [0, 1, 2]
    text = path.read_bytes().split(b"ITEM: ATOMS")[-1].split(b"\n")
    names = text[0].split()
    rows = [line.split() for line in text[1:] if line.strip()]
    assert len(rows) == 216 and any(len(w) > 20 for w in rows[0])
    last = snaps[-1].data
    for k, name in enumerate(n.decode() for n in names):
        if last[name].dtype.kind == "i":
            assert last[name].tolist() == [int(r[k]) for r in rows]
        else:
            assert last[name].tolist() == [float(r[k]) for r in rows], name


def test_row_count_disagreeing_with_the_header(periodic_run, tmp_path):
    """A snapshot with a row too many is an error; one with a row too few reads as cut off."""
    raw = (periodic_run / "particles.dump").read_bytes()
    second = raw.find(b"ITEM: TIMESTEP", 1)
    first_row_end = raw.find(b"\n", raw.find(b"ITEM: ATOMS")) + 1
    row = raw[first_row_end:raw.find(b"\n", first_row_end) + 1]
    extra, missing = tmp_path / "extra.dump", tmp_path / "missing.dump"
    extra.write_bytes(raw[:second] + row + raw[second:])
    last_row = raw.rfind(b"\n", 0, second - 1) + 1
    missing.write_bytes(raw[:last_row] + raw[second:])
    with pytest.raises(ValueError, match="more rows"):
        list(iter_snapshots(extra))
    with pytest.raises(EOFError, match="has 215 rows"):
        list(iter_snapshots(missing))
    # The last snapshot of both files is intact.
    assert last_snapshot(extra).timestep == last_snapshot(missing).timestep == STEPS
