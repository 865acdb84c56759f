import pytest

from olfc.experiments.cli import main


def test_help_lists_experiments(capsys):
    """`olfc-experiment --help` exits 0 and names the hysteresis experiment."""
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    assert "hysteresis" in capsys.readouterr().out


def test_bad_config_is_a_clear_error(tmp_path, capsys):
    """An invalid option value ends with exit code 2 and a one-line error, no traceback."""
    assert main(["hysteresis", "--cycles", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cycles must be >= 2" in err and "Traceback" not in err
