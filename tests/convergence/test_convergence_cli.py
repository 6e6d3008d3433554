"""``belt-twin convergence``: the files it writes, what they hold, and bad input refused."""

from __future__ import annotations

import json

import pytest

from twin.cli import main
from twin.commands.convergence import convergence_summary
from twin.presentation.summary import format_summary


def test_a_small_study_writes_its_folder_and_chooses_a_step_per_purpose(isolated, capsys):
    _, cwd = isolated
    (cwd / "short.toml").write_text("duration = 0.05\n")
    code = main(["convergence", "--scenario", "short.toml", "--controllers", "robust_lq", "--cases", "vertex4",
                 "--subset-samples", "1", "--max-halvings", "0", "--out", "C", "--quiet", "--json"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    folder = cwd / "C"
    assert json.loads(printed.out) == json.loads((folder / "convergence.json").read_text())  # --json: the file
    written = sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))  # and the run marker
    assert written == ["convergence.json", "figures", "report.md", "scenario.toml"]
    assert (folder / "figures" / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((folder / "convergence.json").read_text())
    assert doc["runs"] == ["robust_lq/vertex4"]
    refused = {e["key"] for e in doc["entries"] if e["refused"]}
    assert refused == {"implicitfast@0.0005", "rk4@0.0005", "rk4@0.001"}  # the 0.5 ms stop
    for e in doc["entries"]:
        if not e["refused"]:
            x = e["exact"]
            assert x["max_counts"] == x["max_rad"] / doc["encoder_resolution_rad"] and x["rms_rad"] <= x["max_rad"]
            assert e["cost_s_per_s"] > 0 and "earliest_parting_s" in e["quantized_sensitivity"]
    assert doc["choices"]["reference_runs"]["criterion"].startswith("exact-angle max and RMS error")
    assert doc["reference"]["halving"][0]["step"] == 2.5e-5
    assert "| implicitfast | 0.0001 |" in (folder / "report.md").read_text()
    # without --json: a summary like every command's, from the same document
    text = format_summary(convergence_summary(doc, folder, seconds=1.25))
    lines = text.splitlines()
    assert lines[0] == (f"belt-twin convergence: 1 run (robust_lq/vertex4) x {len(doc['entries'])} steps, "
                        "0.05 s each, in 1.2 s")
    chosen = doc["choices"]["reference_runs"]
    assert any(line.split()[:3] == ["info", "reference", "runs"] and f"{chosen['integrator']} at "
               f"{chosen['step']:g} s" in line for line in lines), text
    ladder = lines[lines.index("Ladder (exact angles against the reference)") + 3:][:len(doc["entries"])]
    assert [line.split()[:2] for line in ladder] == [[e["integrator"], f"{e['step']:g}"] for e in doc["entries"]]
    assert sum("refused" in line for line in ladder) == len(refused)
    assert lines[-1] == (f'Next: physics_integrator = "{chosen["integrator"]}" and physics_timestep = '
                         f'{chosen["step"]:g} in a scenario TOML, then belt-twin reproduce --scenario FILE')
    assert "{" not in text  # no JSON on the terminal


def test_quick_trims_the_runs_and_the_reference_not_the_ladder(isolated, monkeypatch):
    """``--quick``'s settings, caught before any design or run is made; options given beside it win."""
    import twin.convergence
    import twin.design.designs
    from controllers.registry import default_names
    from twin.convergence.runs import LADDER

    seen = []

    class Stop(Exception):
        pass

    def caught(scenario, designs, settings, progress=None):
        seen.append(settings)
        raise Stop

    monkeypatch.setattr(twin.design.designs, "design_all", lambda scenario, names=None: {})
    monkeypatch.setattr(twin.convergence, "run_study", caught)
    for argv in (["--quick"], ["--quick", "--cases", "vertex2", "--subset-samples", "3"]):
        with pytest.raises(Stop):
            main(["convergence", "--out", "C", "--quiet", *argv])
    quick, mixed = seen
    assert quick.ladder == LADDER and quick.controllers == default_names()[:1] and quick.cases == ("vertex1",)
    assert (quick.reference_step, quick.max_halvings, quick.subset_samples) == (5e-5, 0, 1)
    assert mixed.cases == ("vertex2",) and mixed.subset_samples == 3 and mixed.max_halvings == 0
    assert not (isolated[1] / "C").exists()


def test_an_unknown_controller_is_refused_and_nothing_is_written(isolated, capsys):
    _, cwd = isolated
    assert main(["convergence", "--controllers", "lqg", "--out", "C"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--controllers = 'lqg'" in err
    assert not (cwd / "C").exists()
