#!/usr/bin/python3
"""The lint stage of CI (deploy/lint.sh runs it): clang-format and clang-tidy on the C++ lines
changed since a base commit, so that the files others edit are never reformatted wholesale.

The base (printed first):
  1. $LINT_BASE, any revision, when set;
  2. else the merge base of HEAD with the first of $LINT_REF (default: origin/main, main) that
     exists, when it is not HEAD itself: on a branch, everything the branch changed;
  3. else HEAD~1: on main (a fresh clone with full history), what the last commit changed; for
     a merge commit, what the merge brought in. A shallow clone has no HEAD~1 and so no changed
     lines: the stage says so and passes (fetch the history, or set LINT_BASE, to lint).
Changed: the C++ files (.cpp .cc .h .hpp) that differ between the base and the working tree,
and in them the lines that the diff adds or changes.

Checks; each finding on a changed line fails (exit 1):
- clang-format (.clang-format) on the changed lines: the diff it would make is printed;
  --fix applies it.
- clang-tidy (.clang-tidy, compile commands of build/release) on every changed .cpp and, for a
  changed header, on one translation unit of build/release that includes it; a finding counts
  when it is on a changed line, a readability-function-size finding when the function contains
  a changed line. Files not compiled in build/release (the clang-only fuzz targets) are listed
  and skipped.
Usage: lint.py [--fix] [--jobs N] [--no-tidy]
"""
import argparse
import concurrent.futures
import difflib
import json
import os
import pathlib
import re
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "release"
CPP = (".cpp", ".cc", ".h", ".hpp")
DIAGNOSTIC = re.compile(r"^(?P<path>[^\s:][^:]*):(?P<line>\d+):(?P<col>\d+): "
                        r"(?P<kind>warning|error): (?P<message>.*?)(?: \[(?P<check>[^\]]+)\])?$")
FUNCTION_LINES = re.compile(r"note: (\d+) lines including whitespace and comments")


def git(*args, check=True):
    p = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise SystemExit(f"lint: git {' '.join(args)}: {p.stderr.strip()}")
    return p.stdout.strip() if p.returncode == 0 else None


def resolve_base():
    if os.environ.get("LINT_BASE"):
        return git("rev-parse", "--verify", os.environ["LINT_BASE"] + "^{commit}"), "$LINT_BASE"
    head = git("rev-parse", "HEAD")
    for ref in os.environ.get("LINT_REF", "origin/main main").split():
        if git("rev-parse", "--verify", "--quiet", ref + "^{commit}", check=False) is None:
            continue
        base = git("merge-base", "HEAD", ref, check=False)
        if base and base != head:
            return base, f"merge base of HEAD and {ref}"
    parent = git("rev-parse", "--verify", "--quiet", "HEAD~1^{commit}", check=False)
    if parent:
        return parent, "HEAD~1"
    if git("rev-parse", "--is-shallow-repository") == "true":
        return None, "none: a shallow clone has no HEAD~1 (`git fetch --unshallow` or LINT_BASE)"
    return git("hash-object", "-t", "tree", "/dev/null"), "the empty tree (a root commit)"


def changed_lines(base):
    """{relative path: sorted list of (first, last) changed line ranges} of C++ files."""
    names = git("diff", "--name-only", "--diff-filter=d", "--no-renames", base, "--").splitlines()
    out = {}
    for name in names:
        if not name.endswith(CPP):
            continue
        diff = git("diff", "-U0", "--no-color", "--no-renames", base, "--", name)
        ranges = []
        for m in re.finditer(r"^@@ -\S+ \+(\d+)(?:,(\d+))? @@", diff, re.M):
            first, count = int(m.group(1)), int(m.group(2) or 1)
            if count > 0:
                ranges.append((first, first + count - 1))
        if ranges:
            out[name] = ranges
    return out


def touches(ranges, first, last):
    return any(a <= last and first <= b for a, b in ranges)


# ------------------------------------------------------------------------------- clang-format

def check_format(changed, fix):
    failures = 0
    for name, ranges in sorted(changed.items()):
        path = ROOT / name
        original = path.read_text()
        cmd = ["clang-format", "--style=file", f"--assume-filename={path}"]
        cmd += [f"--lines={a}:{b}" for a, b in ranges]
        formatted = subprocess.run(cmd, input=original, capture_output=True, text=True,
                                   check=True, cwd=ROOT).stdout
        if formatted == original:
            continue
        if fix:
            path.write_text(formatted)
            print(f"lint: clang-format: formatted the changed lines of {name}")
            continue
        failures += 1
        sys.stdout.writelines(difflib.unified_diff(
            original.splitlines(True), formatted.splitlines(True), f"a/{name}", f"b/{name}"))
    return failures


# ------------------------------------------------------------------------------- clang-tidy

INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"]+)"', re.M)


def includes(tu, header):
    """Whether the source tu (relative) includes header (relative) directly."""
    parts = pathlib.PurePosixPath(header).parts
    public = "/".join(parts[parts.index("include") + 1:]) if "include" in parts else None
    for spelled in INCLUDE.findall((ROOT / tu).read_text()):
        if spelled == public or (ROOT / tu).parent.joinpath(spelled).resolve() == ROOT / header:
            return True
        if public is None and pathlib.PurePosixPath(spelled).name == parts[-1]:
            return True  # a private header found through -I (tests/service, server/daemon)
    return False


def translation_units(changed):
    """(units, skipped): units maps a TU path (relative) to the changed files it checks."""
    database = BUILD / "compile_commands.json"
    compiled = set()
    for entry in json.loads(database.read_text()):
        path = pathlib.Path(entry["directory"], entry["file"]).resolve()
        if ROOT in path.parents and BUILD not in path.parents:
            compiled.add(str(path.relative_to(ROOT)))
    headers = [h for h in git("ls-files", "*.h", "*.hpp").splitlines()]
    units, skipped = {}, []
    for name in changed:
        if name.endswith((".cpp", ".cc")):
            if name in compiled:
                units.setdefault(name, set()).add(name)
            else:
                skipped.append(f"{name}: not compiled in build/release")
    for name in changed:
        if not name.endswith((".h", ".hpp")):
            continue
        # A unit that is run anyway, else the header's own .cpp (wake.h: wake.cpp), else one in
        # the header's top directory, else any; a header included only through other headers
        # (step_hook.h through daemon.h) is reached through them, nearest first.
        top, stem = name.split("/")[0], pathlib.PurePosixPath(name).stem
        frontier, seen, includers = [name], {name}, []
        while frontier and not includers:
            includers = [tu for tu in compiled if any(includes(tu, h) for h in frontier)]
            frontier = [h for h in headers if h not in seen and any(includes(h, f)
                                                                     for f in frontier)]
            seen.update(frontier)
        includers.sort(key=lambda tu: (tu not in units, pathlib.PurePosixPath(tu).stem != stem,
                                       not tu.startswith(top + "/"), tu))
        if includers:
            units.setdefault(includers[0], set()).add(name)
        else:
            skipped.append(f"{name}: no translation unit of build/release includes it")
    return units, skipped


def run_tidy(unit):
    t0 = time.monotonic()
    p = subprocess.run(["clang-tidy", "-p", str(BUILD), "--quiet", str(ROOT / unit)],
                       capture_output=True, text=True, cwd=ROOT)
    return unit, p.stdout, p.returncode, time.monotonic() - t0


def findings(output, changed, files):
    """The diagnostics of output on changed lines of `files`, each with its notes."""
    blocks, block = [], None
    for line in output.splitlines():
        m = DIAGNOSTIC.match(line)
        if m:
            block = [m, [line]]
            blocks.append(block)
        elif block is not None:
            block[1].append(line)
    out = []
    for m, lines in blocks:
        path = pathlib.Path(m.group("path")).resolve()
        name = str(path.relative_to(ROOT)) if ROOT in path.parents else str(path)
        line = int(m.group("line"))
        if m.group("kind") == "error":  # clang could not compile the unit: always reported
            out.append(((name, line, m.group("col"), m.group("check")), lines))
            continue
        if name not in files:
            continue
        last = line
        if m.group("check") == "readability-function-size":
            n = FUNCTION_LINES.search("\n".join(lines))
            last = line + int(n.group(1)) - 1 if n else line
        if touches(changed[name], line, last):
            out.append(((name, line, m.group("col"), m.group("check")), lines))
    return out


def check_tidy(changed, jobs):
    units, skipped = translation_units(changed)
    for s in skipped:
        print(f"lint: clang-tidy: skipped {s}")
    print(f"lint: clang-tidy: {len(units)} translation unit(s), {jobs} at a time", flush=True)
    seen, failures = set(), 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        for unit, output, rc, seconds in pool.map(run_tidy, sorted(units)):
            found = findings(output, changed, units[unit])
            print(f"lint: clang-tidy {unit}: {seconds:.1f} s, {len(found)} finding(s) on changed "
                  f"lines" + (f" (exit {rc})" if rc else ""), flush=True)
            for key, lines in found:
                if key in seen:
                    continue
                seen.add(key)
                failures += 1
                print("\n".join(lines))
    return failures


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fix", action="store_true", help="apply clang-format to changed lines")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--no-tidy", action="store_true", help="clang-format only")
    args = parser.parse_args()
    t0 = time.monotonic()
    base, why = resolve_base()
    if base is None:
        print(f"lint: base {why}; nothing to check")
        return 0
    changed = changed_lines(base)
    print(f"lint: base {base[:12]} ({why}); {len(changed)} changed C++ file(s), "
          f"{sum(b - a + 1 for r in changed.values() for a, b in r)} changed line(s)")
    format_failures = check_format(changed, args.fix)
    print(f"lint: clang-format: {format_failures} file(s) with changed lines to format"
          + (" (run `bash deploy/lint.sh --fix`)" if format_failures else ""), flush=True)
    tidy_failures = 0 if args.no_tidy or not changed else check_tidy(changed, args.jobs)
    print(f"lint: clang-tidy: {tidy_failures} finding(s) on changed lines; "
          f"{time.monotonic() - t0:.0f} s in all")
    return 1 if format_failures or tidy_failures else 0


if __name__ == "__main__":
    sys.exit(main())
