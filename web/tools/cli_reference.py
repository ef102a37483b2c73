"""Writes web/docs/reference/cli.md from the binary's own help, so the reference cannot drift
from the options the code declares. Python 3 standard library only.

    python3 web/tools/cli_reference.py --bin build/pealab --out web/docs/reference/cli.md
    python3 web/tools/cli_reference.py --bin build/pealab --check web/docs/reference/cli.md

It runs `pealab --help`, then `pealab CMD --help` for every subcommand the help lists (and theirs,
recursively), and prints each verbatim with the binary's path shown as `pealab`. --check exits 1
with a diff when the file differs from what the binary prints now (ctest `docs_cli_reference`).
"""
import argparse
import difflib
import re
import subprocess
import sys

HEADER = """# Command line

Every subcommand of `pealab` and its options, exactly as `pealab CMD --help` prints them. This
page is generated from the binary (`python3 web/tools/cli_reference.py --bin build/pealab --out
web/docs/reference/cli.md`); a test fails when it no longer matches. How the options fit together
is in the guides: [Running the server for a lab](../guides/deployment.md),
[Headless](../guides/headless.md), [Studies and tuning](../guides/studies.md) and
[Real stages](../guides/real-stages.md).
"""


def help_text(binary, path):
    res = subprocess.run([binary, *path, "--help"], capture_output=True, text=True, timeout=60)
    if res.returncode != 0:
        sys.exit(f"cli_reference: `pealab {' '.join(path)} --help` exited {res.returncode}: {res.stderr.strip()}")
    # The usage line names the binary as it was invoked; the docs call it pealab.
    return res.stdout.replace(binary, "pealab").rstrip() + "\n"


def subcommands(text):
    """Names listed under the help's 'Subcommands:' heading (CLI11's layout: two-space indent)."""
    m = re.search(r"^Subcommands:\n((?:  \S.*\n?|\s{20,}.*\n?)*)", text, re.MULTILINE)
    if not m:
        return []
    return [line.split()[0] for line in m.group(1).splitlines() if re.match(r"^  \S", line)]


def render(binary):
    out = [HEADER]

    def walk(path):  # depth first, so a subcommand's own subcommands follow it
        text = help_text(binary, path)
        out.append(f"\n## pealab{''.join(' ' + p for p in path)}\n\n```text\n{text}```\n")
        for s in subcommands(text):
            walk(path + [s])

    walk([])
    return "".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bin", required=True, help="the pealab binary")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="write the reference here")
    g.add_argument("--check", help="exit 1 with a diff when this file is out of date")
    a = ap.parse_args()
    text = render(a.bin)
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            f.write(text)
        return 0
    try:
        with open(a.check, encoding="utf-8") as f:
            have = f.read()
    except FileNotFoundError:
        have = ""
    if have == text:
        print(f"cli_reference: {a.check} matches `pealab --help`")
        return 0
    sys.stdout.writelines(difflib.unified_diff(have.splitlines(True), text.splitlines(True), a.check, "pealab --help"))
    print(f"\ncli_reference: {a.check} is out of date; regenerate it with\n"
          f"  python3 web/tools/cli_reference.py --bin build/pealab --out {a.check}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
