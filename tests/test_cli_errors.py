"""The CLI's error lines: one line each, with control characters shown, whatever the offending text holds."""

from flyaq.cli import main


def test_error_line_shows_controls_and_stays_one_line(tmp_path, capsys):
    # a folder name with an ANSI colour, a newline and a bidi override: all three must come out visible
    bad = tmp_path / "plan\x1b[31m\nred\u202e"
    try:
        code = main(["check", str(bad)])
    except SystemExit as exc:  # main exits only when it runs as the program; given argv it may still exit
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line]
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert "\x1b" not in err and "\u202e" not in err
    assert "\\x1b[31m" in lines[0] and "\\x0a" in lines[0] and "\\u202e" in lines[0]


def test_simulate_result_table_shows_names_as_text():
    # drone names and problems come from the mission: rich markup and terminal escapes must come out as text
    from types import SimpleNamespace as NS

    from rich.console import Console

    from flyaq.simulate.report import print_result

    console = Console(record=True, width=200, force_terminal=True)
    drone = NS(name="[red]x[/red]\x1b[31m", code=0, mode="LAND", landed=True, armed=False, photos=3)
    print_result(console, NS(vehicle_seconds=1.0, wall_seconds=1.0, real_time_factor=1.0, drones=[drone],
                             problems=["bad \x1b[2J"], telemetry="t.csv", events="e.csv"))
    text = console.export_text()
    assert "[red]x[/red]\\x1b[31m" in text and "bad \\x1b[2J" in text
    assert "\x1b" not in text
