"""The measured tables of README.md and docs/validation.md are the ones tools/docs_tables.py
writes from docs/img/results.json (`make docs`): no number in them drifts from the
measurement."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_generated_tables_are_current():
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "docs_tables.py"), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_the_check_notices_a_stale_table(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import docs_tables
    finally:
        sys.path.pop(0)
    readme = tmp_path / "README.md"
    readme.write_text("x\n<!-- generated from docs/img/results.json: validation -->\n| old |\n"
                      "<!-- end generated -->\n")
    for name, (_, table) in list(docs_tables.TARGETS.items()):   # every block to the copy only
        monkeypatch.setitem(docs_tables.TARGETS, name, (readme, table))
    monkeypatch.setattr(docs_tables, "onset_figure", lambda *names: None)   # no picture drawn into docs/img
    assert docs_tables.main(["--check"]) == 1
    assert docs_tables.main([]) == 0 and "| old |" not in readme.read_text()
    assert docs_tables.main(["--check"]) == 0


def test_the_case_key_reference_is_current():
    """docs/reference.md is what `mpsfloe keys --markdown` writes from the schema: a key added,
    removed or changed without regenerating it fails here (regenerate: mpsfloe keys --markdown
    > docs/reference.md)."""
    from mpsfloe.config.reference import reference_markdown
    assert (ROOT / "docs" / "reference.md").read_text() == reference_markdown()


def test_the_reference_names_every_key_and_the_cli_prints_a_section(capsys):
    from mpsfloe.cli import main
    from mpsfloe.config.schema import BodiesCfg, Case
    text = (ROOT / "docs" / "reference.md").read_text()
    for section in Case.model_fields:
        assert f"`[{section}]`" in text or f"`[[{section}]]`" in text, section
    for key in BodiesCfg.model_fields:
        assert f"| `{key}` |" in text, key
    assert main(["keys", "body_model"]) == 0
    assert "`contact_friction`" in capsys.readouterr().out
    assert main(["keys", "bogus"]) == 2


def test_readme_is_short():
    """README.md is the front page, at most 150 lines; the details live in docs/."""
    assert len((ROOT / "README.md").read_text().splitlines()) <= 150


@pytest.mark.slow
def test_the_tutorial_and_the_how_to_guides_run_as_written(tmp_path):
    """Every command of docs/tutorial.md and docs/howto.md, in order, in a scratch folder with
    the tutorial's case file saved as it says: each exits 0, and the runs write what the
    tutorial says they write."""
    import re
    import shlex
    text = (ROOT / "docs" / "tutorial.md").read_text()
    (tmp_path / "my_channel.toml").write_text(re.search(r"```toml\n(.*?)```", text, re.S).group(1))
    commands = [line for doc in (text, (ROOT / "docs" / "howto.md").read_text())
                for block in re.findall(r"```shell\n(.*?)```", doc, re.S) for line in block.strip().splitlines()]
    assert len(commands) >= 8
    for line in commands:
        args = shlex.split(line)
        assert args[0] == "mpsfloe"
        proc = subprocess.run([sys.executable, "-m", "mpsfloe", *args[1:]], cwd=tmp_path,
                              capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, (line, proc.stderr[-2000:])
    assert (tmp_path / "runs" / "my_channel_preview" / "preview.png").exists()
    assert (tmp_path / "runs" / "pier" / "loads.csv").exists()
    assert __import__("json").loads((tmp_path / "runs" / "pier" / "summary.json").read_text())["loads"]["deck"]["peak_N_per_m"] > 0
    for run in ("tutorial_first", "tutorial_fast", "my_channel"):
        for name in ("report.html", "modes.csv", "bodies.csv", "summary.json"):
            assert (tmp_path / "runs" / run / name).exists(), (run, name)
    sweep = tmp_path / "runs" / "my_channel_sweep"
    assert "onset" in __import__("json").loads((sweep / "ensemble.json").read_text())
    assert (sweep / "members.csv").exists() and (sweep / "ensemble.html").exists()


def test_no_tracked_file_cites_numbered_reruns_of_its_history():
    """README and docs say what is true now; what was tried and superseded is in CHANGELOG.md
    or the history. No tracked file speaks of the work's own sittings (a run's own parts are
    its invocations; the word is built here so that this file does not hold it either)."""
    import re
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    if not files:                   # not a git checkout (an sdist): nothing to check
        return
    word = "sess" + "ion"
    pattern = re.compile(rf"{word}", re.I)
    hits = []
    for name in files:
        path = ROOT / name
        if path.suffix not in (".md", ".py", ".toml", ".json", ".txt", ".cfg") or not path.exists():
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{name}:{n}")
    assert not hits, hits[:10]
