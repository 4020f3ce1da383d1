import pytest

from sixdof.scenarios import parse_sequence, sequence_names


def test_the_papers_27_sequences():
    names = sequence_names()
    assert len(names) == 27 and len(set(names)) == 27
    assert names[:2] == ["stability_near_1", "stability_near_2"]
    assert "occlusion_0" in names and "occlusion_v_75" in names and names[-1] == "interaction_hard"
    assert sequence_names(["stability"]) == names[:12]


def test_parse():
    assert parse_sequence("stability_far_3") == {"scenario": "stability", "params": {
        "kind": "far", "viewpoint": 3, "distance_m": 1.5, "distractors": False}}
    assert parse_sequence("occlusion_h_60")["params"] == {"orientation": "h", "occlusion_percent": 60, "distance_m": 1.2}
    assert parse_sequence("interaction_rotation") == {"scenario": "interaction", "params": {"motion": "rotation"}}
    for bad in ("stability_near_5", "occlusion_h_50", "interaction_fast", "../etc"):
        with pytest.raises(ValueError):
            parse_sequence(bad)
