"""Tests for magnav.io.datasets: the pinned registry, fetch, and the UF lab survey loaders."""

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from magnav.calibration.heading import fit_heading_model
from magnav.io import datasets
from magnav.io.datasets import (
    LAB_HEADINGS_DEG,
    LAB_PATHS,
    fetch,
    lab_heading_fit,
    lab_map,
    lab_path,
    lab_survey,
    lab_surveys,
    magnavjl_map,
)
from magnav.maps.grid import GridMap


def test_fetch_unknown_name():
    with pytest.raises(KeyError, match="not a registered"):
        fetch("uf_lab/nope.csv")


def test_fetch_missing_file_in_data_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MAGNAV_DATA_DIR", str(tmp_path))
    with pytest.raises(FileNotFoundError, match="MAGNAV_DATA_DIR") as exc:
        fetch("uf_lab/0_map.csv")
    assert "uf_lab/0_map.csv" in str(exc.value)


def test_fetch_corrupted_copy(tmp_path, monkeypatch):
    good = fetch("uf_lab/90_map.csv")
    (tmp_path / "uf_lab").mkdir()
    bad = tmp_path / "uf_lab" / "90_map.csv"
    bad.write_bytes(Path(good).read_bytes() + b"0,0,0,0\n")
    monkeypatch.setenv("MAGNAV_DATA_DIR", str(tmp_path))
    with pytest.raises(ValueError, match="sha256"):
        fetch("uf_lab/90_map.csv")


def test_fetch_good_copy_elsewhere(tmp_path, monkeypatch):
    good = fetch("uf_lab/figure8_path.csv")
    (tmp_path / "uf_lab").mkdir()
    shutil.copy(good, tmp_path / "uf_lab" / "figure8_path.csv")
    monkeypatch.setenv("MAGNAV_DATA_DIR", str(tmp_path))
    assert fetch("uf_lab/figure8_path.csv") == tmp_path / "uf_lab" / "figure8_path.csv"


def test_registry_lists_lab_files():
    reg = datasets.registry()
    for h in LAB_HEADINGS_DEG:
        assert f"uf_lab/{h}_map.csv" in reg
    for name in LAB_PATHS:
        assert f"uf_lab/{name}.csv" in reg


@pytest.mark.parametrize("heading", LAB_HEADINGS_DEG)
def test_lab_survey_columns(heading):
    df = lab_survey(heading)
    assert list(df.columns) == ["x", "y", "theta", "scalar_mag"]
    assert len(df) == 375
    assert np.isfinite(df.to_numpy()).all()
    assert df.x.min() == -3.0 and df.x.max() == 3.0
    assert df.y.min() == -1.75 and df.y.max() == 1.75
    assert 30000 < df.scalar_mag.min() < df.scalar_mag.max() < 60000


@pytest.mark.parametrize("heading", LAB_HEADINGS_DEG)
def test_lab_map_reproduces_survey_nodes(heading):
    m = lab_map(heading)
    assert m.shape == (15, 25)
    assert m.extent == (-3.0, 3.0, -1.75, 1.75)
    assert m.dx == 0.25 and m.dy == 0.25
    df = lab_survey(heading)
    np.testing.assert_array_equal(m(df.x.to_numpy(), df.y.to_numpy()), df.scalar_mag.to_numpy())


def test_lab_map_cubic_and_outside():
    df = lab_survey(0)
    m = lab_map(0, method="cubic", outside="nan")
    np.testing.assert_allclose(m(df.x.to_numpy(), df.y.to_numpy()), df.scalar_mag.to_numpy(),
                               rtol=1e-10)
    assert np.isnan(m(3.5, 0.0))
    with pytest.raises(ValueError, match="outside the map"):
        lab_map(0)(3.5, 0.0)


def test_lab_headings_differ():
    # the platform's heading-dependent field: surveys differ by hundreds of nT
    d = lab_map(0).values - lab_map(180).values
    assert 100 < abs(np.median(d)) < 5000


def test_bad_heading():
    with pytest.raises(ValueError, match="heading_deg must be one of"):
        lab_survey(45)
    with pytest.raises(ValueError, match="heading_deg must be one of"):
        lab_map(360)


def test_lab_survey_missing_column(tmp_path, monkeypatch):
    # a file with a wrong header, registered under a temporary sha
    src = Path(fetch("uf_lab/0_map.csv")).read_text().splitlines()
    text = "\n".join(["# x,y,theta,field"] + src[1:]) + "\n"
    (tmp_path / "uf_lab").mkdir()
    p = tmp_path / "uf_lab" / "0_map.csv"
    p.write_text(text)
    reg = dict(datasets.registry())
    reg["uf_lab/0_map.csv"] = (datasets._sha256(p), reg["uf_lab/0_map.csv"][1])
    monkeypatch.setattr(datasets, "registry", lambda: reg)
    monkeypatch.setenv("MAGNAV_DATA_DIR", str(tmp_path))
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['scalar_mag'\]"):
        lab_survey(0)


@pytest.mark.parametrize("name", LAB_PATHS)
def test_lab_path(name):
    pts = lab_path(name)
    assert pts.ndim == 2 and pts.shape[1] == 2 and pts.shape[0] > 10
    assert np.isfinite(pts).all()
    np.testing.assert_array_equal(lab_path(name + ".csv"), pts)
    # waypoints of a room-sized floor (the lawn-mower path is in its own frame, 0..4.75 m)
    assert np.ptp(pts, axis=0).max() < 10.0 and np.ptp(pts, axis=0).min() > 0.5


def test_lab_path_unknown():
    with pytest.raises(ValueError, match="unknown lab path"):
        lab_path("spiral")


def test_load_field_names_and_user_csv(tmp_path):
    from magnav.io.datasets import load_field

    syn = load_field("synthetic")
    assert syn(3.0, 0.75) == pytest.approx(26000.0)
    assert load_field("synthetic_25000")(3.0, 0.75) == pytest.approx(50000.0)
    assert load_field("lab").shape == (15, 25)
    xx, yy = np.meshgrid(np.arange(4) * 0.5, np.arange(3) * 0.5)
    df = pd.DataFrame({"x": xx.ravel(), "y": yy.ravel(), "b": 30000 + 10 * xx.ravel()})
    path = tmp_path / "survey.csv"
    df.sample(frac=1.0, random_state=0).to_csv(path, index=False)
    mine = load_field(str(path))
    assert mine(1.25, 0.3) == pytest.approx(30012.5)
    df.rename(columns={"b": "B"}).to_csv(path, index=False)
    with pytest.raises(ValueError, match="missing column"):
        load_field(str(path))
    with pytest.raises(ValueError, match="neither"):
        load_field("moon")


def test_load_field_reads_the_lab_file_format(tmp_path):
    from magnav.io.datasets import fetch, load_field

    path = tmp_path / "lab_copy.csv"
    shutil.copy(fetch("uf_lab/0_map.csv"), path)
    mine = load_field(str(path))
    ref = load_field("lab")
    np.testing.assert_array_equal(mine.values, ref.values)


def test_lab_heading_fit_is_the_heading_model_of_the_surveys():
    """lab_heading_fit() (it replaced magnav.lab.fit_heading_model) is the heading model of the
    four lab surveys, and of the surveys it is given; its options reach the fit."""
    surveys = lab_surveys()
    a, b = lab_heading_fit(), fit_heading_model(surveys)
    np.testing.assert_array_equal(a.map.values, b.map.values)
    assert a.coef == b.coef
    three = {h: surveys[h] for h in list(surveys)[:3]}
    c, d = lab_heading_fit(three, heading="nominal"), fit_heading_model(three, heading="nominal")
    np.testing.assert_array_equal(c.map.values, d.map.values)
    assert c.coef == d.coef and c.coef != a.coef


def _old_magnavjl():
    """The equirectangular placement magnavjl_map used before (file's dx, dy from 0)."""
    import scipy.io

    raw = scipy.io.loadmat(fetch("magnavjl/test_data_map.mat"), squeeze_me=True,
                           struct_as_record=False)["map_data"]
    lon, lat = np.asarray(raw.xx, dtype=float), np.asarray(raw.yy, dtype=float)
    old = GridMap(np.arange(lon.size) * float(raw.dx), np.arange(lat.size) * float(raw.dy),
                  np.asarray(raw.map, dtype=float))
    return old, lon, lat


def test_magnavjl_map_is_projected_and_matches_the_old_placement():
    """The differences stated in magnavjl_map's docstring."""
    from pyproj import Transformer

    new = magnavjl_map()
    old, lon, lat = _old_magnavjl()
    assert new.shape == (99, 99) and new.altitude == 305.0
    assert "+proj=tmerc +lat_0=39.065 +lon_0=-95.375" in new.crs
    assert new.attrs["source"] == "magnavjl/test_data_map.mat"
    fwd = Transformer.from_crs("EPSG:4326", new.crs, always_xy=True)
    lo, la = np.meshgrid(lon, lat)
    nx_, ny_ = fwd.transform(lo, la)
    ox, oy = np.meshgrid(old.x, old.y)
    d = np.hypot(nx_ - ox, ny_ - oy)
    assert d.max() == pytest.approx(749, abs=1) and d.mean() == pytest.approx(442, abs=1)
    xx, yy = np.meshgrid(new.x, new.y)
    assert old.contains(xx, yy).all()
    dv = new.values - old(xx, yy)  # the same (x, y)
    assert np.abs(dv).max() == pytest.approx(154.6, abs=0.1)
    assert np.sqrt(np.mean(dv**2)) == pytest.approx(20.5, abs=0.1)
    assert old(20000.0, 55000.0) == pytest.approx(-333.96, abs=0.01)
    assert new(20000.0, 55000.0) == pytest.approx(-324.19, abs=0.01)
    # the same (lon, lat): both maps are bilinear in lon/lat
    qlo, qla = Transformer.from_crs(new.crs, "EPSG:4326", always_xy=True).transform(xx, yy)
    px = (qlo - lon[0]) / (lon[-1] - lon[0]) * old.x[-1]
    py = (qla - lat[0]) / (lat[-1] - lat[0]) * old.y[-1]
    same = old(np.clip(px, 0, old.x[-1]), np.clip(py, 0, old.y[-1]))
    assert np.abs(new.values - same).max() < 1e-9
