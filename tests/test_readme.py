"""The README's examples work as written: every `racingline ...` command in its shell blocks
(and in docs/*.md) is a valid invocation of today's parser, every input file they name exists
(in the clone, or written by an earlier example: nothing outside it), the quick ones run in
order from a clean working folder laid out as the clone is (with its examples/), and the
Python block runs. The layout section names the package's modules, every one of them, and
no module that is gone; local links resolve.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import runpy
import shlex
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from torcs_helpers import need_torcs

from racingline import demo
from racingline.cli import build_parser, main
from racingline.errors import InputError
from racingline.track import load_track

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PACKAGE = ROOT / "src" / "racingline"
#: suffixes that make an argument a file name rather than a built-in name
FILE_SUFFIXES = (".csv", ".toml", ".gpx", ".json", ".html", ".py")
#: commands that are parsed and checked but not run here, and why
NOT_RUN = {
    ("view",): "serves the report until Ctrl-C (tests/test_report.py::test_view_serves_the_report "
               "runs it)",
    ("torcs", "race"): "calibrates by test races for minutes (tests/test_torcs.py races)",
}
#: the set-up commands of the Quick start, which this test is run by, not runs
SETUP = (("pip", "install"), ("python", "-m", "pytest"))


def blocks(path: Path, lang: str) -> list[str]:
    """The fenced code blocks of `lang` in a Markdown file."""
    return re.findall(rf"^```{lang}\n(.*?)^```", path.read_text(encoding="utf-8"),
                      re.MULTILINE | re.DOTALL)


def commands(path: Path) -> list[list[str]]:
    """Each command of the shell blocks, as argv: lines split as the shell does, comments
    dropped, `a && b` as two commands."""
    out = []
    for block in blocks(path, "sh"):
        for line in block.splitlines():
            argv: list[str] = []
            for token in shlex.split(line, comments=True) + ["&&"]:
                if token == "&&":
                    if argv:
                        out.append(argv)
                    argv = []
                else:
                    argv.append(token)
    return out


def parse(argv: list[str]):
    """argparse's namespace for a `racingline` argv, or a test failure with its message."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            return build_parser().parse_args(argv[1:])
    except SystemExit:
        pytest.fail(f"not a valid invocation: {shlex.join(argv)}\n{err.getvalue()}")


def subcommand(args) -> tuple[str, ...]:
    sub = getattr(args, "torcs_command", None) or getattr(args, "track_command", None)
    return (args.command, sub) if sub else (args.command,)


def is_file_name(value: str) -> bool:
    return "/" in value or value.endswith(FILE_SUFFIXES)


def inputs(args) -> list[str]:
    """The file names among the arguments a command reads (not TORCS's own names)."""
    names = list(getattr(args, "runs", None) or [])
    keys = ("line", "init", "pins", "recorded", "file")
    if args.command != "torcs":
        keys += ("track", "car")
    names += [getattr(args, k) for k in keys if isinstance(getattr(args, k, None), str)]
    return [n for n in names if is_file_name(n)]


def outputs(argv: list[str], args) -> list[str]:
    """What a command writes: its run folder or file (given or default)."""
    if argv[:3] == ["python", "-m", "racingline.demo"]:
        return [argv[3]]
    if argv[0] != "racingline":
        return []
    found = [getattr(args, k, None) for k in ("out", "output")]
    return [f for f in found if isinstance(f, str)]


def is_setup(argv: list[str]) -> bool:
    return any(tuple(argv[:len(s)]) == s for s in SETUP)


README_COMMANDS = commands(README)
DOCS_COMMANDS = [(p.name, argv) for p in DOCS for argv in commands(p)]


def label(argv: list[str]) -> str:
    return shlex.join(argv)[:70]


def test_the_readme_has_the_quick_start_and_commands():
    quick = blocks(README, "sh")[0].strip().splitlines()
    assert len(quick) == 2, "the Quick start is exactly two set-up commands"
    assert quick[0].startswith("pip install . && racingline optimize ")
    assert quick[1].endswith("&& python -m pytest")
    shown = {subcommand(parse(a)) for a in README_COMMANDS if a[0] == "racingline"}
    every = {(c,) for c in ("laptime", "optimize", "drive", "report", "view", "compare",
                            "tracks")}
    assert every | {("track", "from-gps"), ("torcs", "setup"), ("torcs", "race")} <= shown


def test_pip_installs_extras_that_exist():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    named = [m.split(",") for argv in README_COMMANDS if argv[:2] == ["pip", "install"]
             for m in re.findall(r"\[(.*?)\]", " ".join(argv))]
    assert named, "the Quick start installs the test extras"
    for group in named:
        for extra in group:
            assert extra in extras, f"pip install names the extra '{extra}', not in pyproject"


@pytest.mark.parametrize("argv", README_COMMANDS, ids=label)
def test_readme_command_is_valid(argv):
    """A command of a kind the test knows; a `racingline` one parses, and every file it reads
    is in the clone, or written by an earlier example."""
    if argv[0] != "racingline":
        assert is_setup(argv) or argv[:3] == ["python", "-m", "racingline.demo"], \
            f"a README command this test does not know how to check: {shlex.join(argv)}"
        return
    args = parse(argv)
    earlier = README_COMMANDS[:README_COMMANDS.index(argv)]
    written = [Path(o) for a in earlier
               for o in outputs(a, parse(a) if a[0] == "racingline" else None)]
    for name in inputs(args):
        path = Path(name)
        if any(w == path or w in path.parents for w in written):
            continue
        assert not name.startswith(".."), f"{shlex.join(argv)}: {name} is outside the clone"
        assert (ROOT / path).exists(), \
            f"{shlex.join(argv)}: names {name}, which is not in the clone, nor written before"


@pytest.mark.parametrize("page, argv", DOCS_COMMANDS,
                         ids=[f"{p}: {label(a)}" for p, a in DOCS_COMMANDS])
def test_docs_command_parses(page, argv):
    if argv[0] == "racingline":
        parse(argv)


def parser_options(parser=None) -> set[str]:
    """Every option string of the `racingline` parser and its subcommands."""
    parser = parser or build_parser()
    found = set()
    for action in parser._actions:  # argparse keeps no public list of them
        found.update(s for s in action.option_strings if s.startswith("--"))
        if isinstance(action.choices, dict):  # the subcommands' parsers
            for sub in action.choices.values():
                found |= parser_options(sub)
    return found


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.name)
def test_options_named_in_the_text_exist(page):
    """An option the prose names (`--name` in backticks) is one of the command's (a renamed
    option fails here as in the examples)."""
    named = set(re.findall(r"`(--[a-z][a-z-]*)", page.read_text(encoding="utf-8")))
    unknown = named - parser_options()
    assert not unknown, f"{page.name} names options no command has: {sorted(unknown)}"


# ------------------------------------------------------------------------ running them


@dataclass
class Session:
    """The README's commands run in order in one working folder laid out as a clone is:
    `repo/examples` (the clone's), nothing beside `repo`."""

    repo: Path
    results: dict[int, tuple[str, str]] = field(default_factory=dict)

    def outcome(self, i: int) -> tuple[str, str]:
        """('ok' | 'skip' | 'fail', detail) of command i, running those before it first."""
        for j in range(len(self.results), i + 1):
            self.results[j] = self._run(README_COMMANDS[j])
        return self.results[i]

    def _run(self, argv: list[str]) -> tuple[str, str]:
        if is_setup(argv):
            return "skip", "a set-up command (installs the package, or is this test run)"
        if argv[0] == "racingline":
            args = parse(argv)
            why = NOT_RUN.get(subcommand(args)) or ("--calibrate races test laps for minutes"
                                                    if getattr(args, "calibrate", None) else None)
            if why:
                return "skip", why
            if args.command == "torcs":
                try:
                    need_torcs(build=True)
                except pytest.skip.Exception as skip:
                    return "skip", str(skip)
            run = main
        else:
            run = demo.main
        out, err = io.StringIO(), io.StringIO()
        cwd = Path.cwd()
        os.chdir(self.repo)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = run(argv[1:] if argv[0] == "racingline" else argv[3:])
        finally:
            os.chdir(cwd)
        if code != 0:
            return "fail", f"exit {code}: {err.getvalue().strip()[-2000:]}"
        return "ok", out.getvalue()


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Session:
    base = tmp_path_factory.mktemp("clone")
    repo = base / "repo"
    repo.mkdir()
    (repo / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
    return Session(repo)


def not_run(argv: list[str]) -> str | None:
    """Why an example is only parsed, not run here (None: it runs): the set-up commands,
    a server, minutes of TORCS test races (each is run by its own test)."""
    if is_setup(argv):
        return "a set-up command"
    if argv[0] != "racingline":
        return None
    args = parse(argv)
    return NOT_RUN.get(subcommand(args)) or ("--calibrate races test laps for minutes"
                                            if getattr(args, "calibrate", None) else None)


#: the examples run as written (every one is parsed by test_readme_command_is_valid)
RUN = [i for i, argv in enumerate(README_COMMANDS) if not_run(argv) is None]


@pytest.mark.parametrize("i", RUN, ids=[label(README_COMMANDS[i]) for i in RUN])
def test_readme_command_runs(session, i):
    status, detail = session.outcome(i)
    if status == "skip":
        pytest.skip(detail)
    assert status == "ok", f"{shlex.join(README_COMMANDS[i])}: {detail}"


def test_readme_runs_write_what_it_says(session):
    """The README's run folders exist once its commands ran: the report's inputs and the
    compare's output."""
    for i in range(len(README_COMMANDS)):
        session.outcome(i)
    ran = [README_COMMANDS[i] for i, (s, _) in session.results.items() if s == "ok"]
    for argv in ran:
        for out in outputs(argv, parse(argv) if argv[0] == "racingline" else None):
            assert (session.repo / out).exists(), f"{shlex.join(argv)} did not write {out}"


def test_readme_python_block_runs(session, capsys):
    """The Python block runs in the clone's folder; its two lap times (the optimizer's and the
    estimate of its line) are one figure."""
    (code,) = blocks(README, "python")
    cwd = Path.cwd()
    os.chdir(session.repo)
    try:
        exec(compile(code, "README.md (python)", "exec"), {"__name__": "readme"})
    finally:
        os.chdir(cwd)
    lines = capsys.readouterr().out.split("\n")
    assert float(lines[0].split()[0]) == float(lines[1])


def test_the_hill_climb_is_what_its_script_writes(tmp_path):
    """examples/hillclimb.csv comes from examples/make_hillclimb.py, as the README says, and
    is an open stage: the finish far from the start."""
    script = runpy.run_path(str(ROOT / "examples" / "make_hillclimb.py"))
    with contextlib.redirect_stdout(io.StringIO()):
        script["main"](str(tmp_path / "hillclimb.csv"))
    shipped = ROOT / "examples" / "hillclimb.csv"
    assert (tmp_path / "hillclimb.csv").read_text() == shipped.read_text()
    with pytest.raises(InputError, match="not a closed loop"):
        load_track(shipped)


# ------------------------------------------------------------------- layout and links


def layout_names() -> set[str]:
    """The backticked names of the README's layout section (`src/racingline/`: ...)."""
    text = README.read_text(encoding="utf-8")
    section = text[text.index("## Layout"):]
    section = section[:section.index("`tests/`")]
    return set(re.findall(r"`([A-Za-z_][\w.-]*)/?`", section))


def package_modules() -> set[str]:
    """Every module, sub-package and data file of the package, by its own name."""
    found = set()
    for path in PACKAGE.rglob("*"):
        if "__pycache__" in path.parts or path.name.startswith("__"):
            continue
        if path.suffix == ".py" or path.is_dir():
            found.add(path.stem if path.suffix == ".py" else path.name)
        elif path.suffix in (".html", ".js"):
            found.add(path.name)
    return found


def test_layout_names_every_module_and_only_modules():
    named, modules = layout_names(), package_modules()
    named -= {"racingline"}  # the command, in `cli`'s entry
    assert not named - modules, f"the layout names modules that do not exist: {named - modules}"
    missing = modules - named - {"cars", "Makefile"}
    assert not missing, f"the layout does not name: {sorted(missing)}"


@pytest.mark.parametrize("page", [README, *DOCS, ROOT / "bench" / "README.md"],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_local_links_resolve(page):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
        if "://" in target:
            continue
        assert (page.parent / target).exists(), f"{page.name}: a link to {target}, not there"
