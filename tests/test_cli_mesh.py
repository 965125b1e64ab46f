"""``vpfea mesh`` and solid mesh flags: bad input fails naming the flag."""

import pytest


def test_bad_cli_inputs_fail_with_clear_errors(capsys):
    """The command line names its flags (the library's errors name fields, see above)."""
    from validation.cli import main

    for argv, text in [
        (["mesh", "--order", "3"], "--order"),
        (["mesh", "--circumferential", "0"], "--circumferential"),
        (["mesh", "--mesh-size", "0"], "--mesh-size"),
        (["mesh", "--rods", "nonsense"], "--rods"),
        (["modes", "--model", "solid", "--rods", "sliding"], "--rods sliding"),
        (["modes", "--model", "solid", "--eigensolver", "arpack"], "--eigensolver"),
        (["static", "--model", "solid", "--tension", "1-1=5"], "gravity only"),
    ]:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
        assert text in capsys.readouterr().err
