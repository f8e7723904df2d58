"""Tests for magnav.maps.metadata: the metadata of a GridMap (crs, altitude, units, attrs)."""

import pickle

import numpy as np
import pytest

from magnav.maps.grid import GridMap
from magnav.maps.metadata import RESERVED_ATTRS, check_metadata


def _map(**kw):
    x = np.linspace(0.0, 3.0, 4)
    y = np.linspace(-1.0, 1.0, 5)
    return GridMap(x, y, np.add.outer(y, 2 * x), **kw)


def test_defaults_and_values():
    m = _map()
    assert (m.crs, m.altitude, m.units, dict(m.attrs)) == (None, None, "nT", {})
    m2 = _map(crs="EPSG:32615", altitude=305, units="nT", attrs={"source": "a.nc", "k": (1, 2)})
    assert (m2.crs, m2.altitude, dict(m2.attrs)) == ("EPSG:32615", 305.0, {"source": "a.nc",
                                                                            "k": (1, 2)})
    assert isinstance(m2.altitude, float)
    # metadata changes no number
    px, py = np.array([0.3, 2.9]), np.array([-0.7, 0.4])
    assert np.array_equal(m(px, py), m2(px, py))
    assert np.array_equal(m.gradient(px, py)[0], m2.gradient(px, py)[0])


def test_attrs_are_a_copy():
    src = {"source": "a.nc"}
    m = _map(attrs=src)
    src["source"] = "changed"
    a = m.attrs
    assert isinstance(a, dict) and a == {"source": "a.nc"}
    a["source"] = "x"
    assert m.attrs["source"] == "a.nc"


def test_attr_values_are_normalised():
    _, _, _, a = check_metadata(None, None, "nT", {"i": np.int64(3), "f": np.float32(0.5),
                                                   "v": np.array([1.0, 2.0]), "s": ["a", "b"]})
    assert a == {"i": 3, "f": 0.5, "v": (1.0, 2.0), "s": ("a", "b")}
    assert type(a["i"]) is int and type(a["f"]) is float


@pytest.mark.parametrize("kw, exc, match", [
    ({"crs": 4326}, TypeError, "crs must be"),
    ({"crs": " "}, ValueError, "crs is an empty"),
    ({"altitude": "high"}, TypeError, "altitude must be a number"),
    ({"altitude": True}, TypeError, "altitude must be a number"),
    ({"altitude": float("nan")}, ValueError, "altitude must be finite"),
    ({"units": 1}, TypeError, "units must be a string"),
    ({"units": ""}, ValueError, "units is an empty"),
    ({"attrs": [1]}, TypeError, "attrs must be a mapping"),
    ({"attrs": {1: "a"}}, TypeError, "keys must be strings"),
    ({"attrs": {"units": "nT"}}, ValueError, "map argument of its own"),
    ({"attrs": {"flag": True}}, TypeError, "bool"),
    ({"attrs": {"d": {"a": 1}}}, TypeError, r"attrs\['d'\] is a dict"),
    ({"attrs": {"m": np.zeros((2, 2))}}, TypeError, "shape"),
])
def test_bad_metadata(kw, exc, match):
    with pytest.raises(exc, match=match):
        _map(**kw)


def test_reserved_names_are_the_arguments():
    assert RESERVED_ATTRS == ("crs", "altitude", "units")


def test_pickle_round_trip_and_old_pickles():
    m = _map(crs="EPSG:32615", altitude=10.0, attrs={"source": "a"})
    m2 = pickle.loads(pickle.dumps(m))
    assert (m2.crs, m2.altitude, dict(m2.attrs)) == ("EPSG:32615", 10.0, {"source": "a"})
    old = _map()  # a map pickled before the metadata existed has none of its attributes
    for k in ("_crs", "_altitude", "_units", "_attrs"):
        del old.__dict__[k]
    m3 = pickle.loads(pickle.dumps(old))
    assert (m3.crs, m3.altitude, m3.units, dict(m3.attrs)) == (None, None, "nT", {})
    assert np.array_equal(m3(1.5, 0.25), _map()(1.5, 0.25))


def test_xarray_methods_round_trip():
    m = _map(crs="EPSG:32615", altitude=120.0, attrs={"source": "a.nc", "r": (1.0, 2.0)})
    da = m.to_xarray()
    assert da.dims == ("y", "x") and da.name == "b"
    assert da.attrs == {"units": "nT", "crs": "EPSG:32615", "altitude": 120.0,
                        "source": "a.nc", "r": [1.0, 2.0]}
    back = GridMap.from_xarray(da, method="cubic", outside="nan")
    assert np.array_equal(back.x, m.x) and np.array_equal(back.y, m.y)
    assert np.array_equal(back.values, m.values)
    assert (back.crs, back.altitude, back.units, dict(back.attrs)) == (
        m.crs, m.altitude, m.units, dict(m.attrs))
    assert (back.method, back.outside) == ("cubic", "nan")
