"""Scenes: round trips, edits, and bad input as iss.SceneError with the file and JSON path."""
import json

import pytest

import iss
from conftest import scene_path


def test_load_round_trips_through_dict(case_study):
    d = case_study.to_dict()
    again = iss.Scene.from_dict(json.loads(json.dumps(d)))
    assert again.to_dict() == d
    assert again == case_study
    # The file's defaults are expanded per strand; the values are the file's.
    raw = json.loads(scene_path("case-study-v1").read_text())
    assert [s.id for s in case_study.strands] == [s["id"] for s in raw["strands"]]
    assert case_study.strand("3").length == raw["strands"][2]["length"]
    assert case_study.strand("2").twist_end_deg == raw["defaults"]["twist_end_deg"]
    assert case_study.crossings[0].order == raw["crossings"][0]["order"].split(">")


def test_every_case_study_scene_round_trips():
    for path in sorted(scene_path("x").parent.glob("case-study-*.json")):
        s = iss.Scene.load(path)
        assert iss.Scene.from_dict(s.to_dict()).to_dict() == s.to_dict(), path.name


def test_scene_error_is_a_value_error_naming_file_and_path(case_study):
    d = case_study.to_dict()
    d["strands"][1]["length"] = 1.0  # shorter than its span
    with pytest.raises(iss.SceneError) as e:
        iss.Scene.from_dict(d, source="mine.json")
    assert isinstance(e.value, ValueError)
    assert e.value.file == "mine.json"
    assert e.value.json_path == "strands[1].length"
    assert "shorter than the span" in e.value.reason
    assert str(e.value).startswith("mine.json: strands[1].length: ")


def test_missing_file_names_it(tmp_path):
    missing = tmp_path / "nothing.json"
    with pytest.raises(iss.SceneError) as e:
        iss.Scene.load(missing)
    assert e.value.file == str(missing) and e.value.json_path == "$"


def test_malformed_file_names_the_field(tmp_path):
    p = tmp_path / "bad.json"
    d = json.loads(scene_path("case-study-v1").read_text())
    d["crossings"][0]["order"] = "1>9"
    p.write_text(json.dumps(d))
    with pytest.raises(iss.SceneError) as e:
        iss.Scene.load(p)
    assert (e.value.file, e.value.json_path) == (str(p), "crossings[0].order")


def test_edits_are_validated_when_the_scene_is_used(case_study):
    s = case_study.copy()
    s.strands[0].material.thickness = -0.006
    with pytest.raises(iss.SceneError) as e:
        iss.solve(s)
    assert e.value.json_path == "strands[0].material.thickness"
    assert case_study.strands[0].material.thickness == 0.006  # the copy was edited, not the original
    s = case_study.copy()
    s.crossings[0].order = ["1", "2", "2"]
    with pytest.raises(iss.SceneError) as e:
        s.validate()
    assert e.value.json_path == "crossings[0].order"


def test_a_nan_field_is_named(case_study):
    s = case_study.copy()
    s.crossings[0].handle = (0.1, float("nan"), 2.0)
    with pytest.raises(iss.SceneError) as e:
        iss.solve(s)
    assert e.value.json_path == "crossings[0].handle[1]"


def test_crossing_point_round_trips_and_is_validated(case_study):
    d = case_study.to_dict()
    assert d["crossings"][0]["crossing_point"] == "nearest-vertex"
    d["crossings"][0]["crossing_point"] = "interpolated"
    s = iss.Scene.from_dict(d)
    assert s.crossings[0].crossing_point == "interpolated" and s.to_dict() == d
    s.crossings[0].crossing_point = "somewhere"
    with pytest.raises(iss.SceneError) as e:
        s.validate()
    assert e.value.json_path == "crossings[0].crossing_point"
