import json

from hetmill.common.provenance import params_hash, write_run_json


def test_hash_ignores_key_order_and_sees_values(tmp_path):
    assert params_hash({"a": 1, "b": 2.0}) == params_hash({"b": 2.0, "a": 1})
    assert params_hash({"a": 1}) != params_hash({"a": 2})
    path = write_run_json(tmp_path / "x", {"speed_rpm": 13.5})
    assert json.loads(path.read_text()) == {"speed_rpm": 13.5}
