"""``belt-twin convergence``: the files it writes, what they hold, and bad input refused."""

from __future__ import annotations

import json

from twin.cli import main


def test_a_small_study_writes_its_folder_and_chooses_a_step_per_purpose(isolated, capsys):
    _, cwd = isolated
    (cwd / "short.toml").write_text("duration = 0.05\n")
    code = main(["convergence", "--scenario", "short.toml", "--controllers", "robust_lq", "--cases", "vertex4",
                 "--subset-samples", "1", "--max-halvings", "0", "--out", "C", "--quiet"])
    assert code == 0, capsys.readouterr().err
    folder = cwd / "C"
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


def test_an_unknown_controller_is_refused_and_nothing_is_written(isolated, capsys):
    _, cwd = isolated
    assert main(["convergence", "--controllers", "lqg", "--out", "C"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "--controllers = 'lqg'" in err
    assert not (cwd / "C").exists()
