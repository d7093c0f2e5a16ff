"""A NaN setting is refused as NaN (not as an overflow), naming the field and its range."""
import dataclasses

import pytest

import ftcontrol
from symbolic.errors import InputError
from symbolic.problem.file import load_problem


@pytest.mark.parametrize("value", [float("nan"), (float("nan"),)])
def test_api_check_refuses_nan_gain_naming_field_and_range(value):
    p = load_problem("examples/example.toml")
    q = p.replace(controller=dataclasses.replace(p.controller, k2=value))
    with pytest.raises(InputError, match=r"controller\.k2: nan is not allowed for controller\.k2; allowed: a finite number > 0") as info:
        ftcontrol.check(q, run=False)
    assert "overflow" not in str(info.value)


def test_cli_check_nan_gain_exit_2(tmp_path, capsys):
    from ftcontrol.cli import main

    text = open("examples/example.toml").read()
    assert "k2 = 3.0" in text
    path = tmp_path / "nan.toml"
    path.write_text(text.replace("k2 = 3.0", "k2 = nan"))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "nan is not allowed for controller.k2; allowed: a finite number > 0" in err and "overflow" not in err
