"""Output for logs and scripts: when stderr is not a terminal, no message is broken in two."""

from __future__ import annotations

from orlcli.output.console import ConsoleProgress


def test_a_long_note_stays_one_line_when_stderr_is_not_a_terminal(capsys) -> None:
    command = "orl riverswim " + " ".join(f"--option-{i} value-{i}" for i in range(20))
    ConsoleProgress(enabled=True).note(f"part2-riverswim: {command}")
    err = capsys.readouterr().err
    assert err == f"part2-riverswim: {command}\n"  # one line, whatever its length


def test_a_quiet_progress_prints_nothing(capsys) -> None:
    ConsoleProgress(enabled=False).note("hidden")
    assert capsys.readouterr().err == ""
