"""One `hetmill` command runs every stage; a stage's params file sets its options."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from hetmill.cli import main
from liggghts_inputs.parameters import MillParameters
from liggghts_inputs.prepare import run_folder_name

REPO = Path(__file__).resolve().parents[1]


def test_the_installed_command_lists_every_stage():
    hetmill = Path(sys.executable).with_name("hetmill")
    done = subprocess.run([str(hetmill), "-h"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for stage in ("dem", "fields", "kinematics", "mill", "lab-drum", "calibrate", "validate"):
        assert stage in done.stdout


def test_a_stage_subcommand_runs_that_stage(capsys):
    import yaml

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    assert main(["dem", "folder", "--config", str(REPO / "config" / "config.yaml"), "--mill", "test_mill"]) == 0
    assert capsys.readouterr().out.strip() == run_folder_name(MillParameters.from_config("test_mill",
                                                                                         config["mills"]["test_mill"]))


def test_a_params_file_sets_the_options_and_names_a_bad_key(tmp_path):
    import argparse

    from hetmill.common.provenance import parse_args_with_params

    def parser():
        p = argparse.ArgumentParser(prog="stage")
        p.add_argument("--n-streamlines", type=int, default=20)
        p.add_argument("--diameter", type=float)
        return p

    params = tmp_path / "params.json"
    params.write_text(json.dumps({"drum": {"diameter": 0.2}, "kinematics": {"n_streamlines": 7}, "code": "x"}))
    args = parse_args_with_params(parser(), ["--params", str(params)], "drum", "kinematics", required=("diameter",))
    assert (args.diameter, args.n_streamlines) == (0.2, 7)
    args = parse_args_with_params(parser(), ["--params", str(params), "--n-streamlines", "9"], "drum", "kinematics",
                                  required=("diameter",))
    assert args.n_streamlines == 9   # the command line wins
    params.write_text(json.dumps({"kinematics": {"n_streamline": 7}}))
    with pytest.raises(ValueError, match=r"params file .*params.json: keys \['n_streamline'\]"):
        parse_args_with_params(parser(), ["--params", str(params), "--diameter", "1"], "kinematics")
    with pytest.raises(ValueError, match="no 'drum' object"):
        parse_args_with_params(parser(), ["--params", str(params)], "drum")
    with pytest.raises(SystemExit):  # a required option that neither the command line nor a file gives
        parse_args_with_params(parser(), [], "drum", required=("diameter",))
