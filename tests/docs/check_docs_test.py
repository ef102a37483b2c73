"""The docs checker catches what it is there for: a small repository is rendered with the real
renderer (web/tools/render_docs.mjs) and checked, first intact, then with one fault at a time."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SRC = os.environ.get("PEALAB_SOURCE") or os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
NODE = os.environ.get("NODE") or shutil.which("node")
RENDER = os.path.join(SRC, "web", "tools", "render_docs.mjs")
CHECK = os.path.join(SRC, "tests", "docs", "check_docs.py")

GOOD = {
    "README.md": "# demo\n\nSee the [guide](web/docs/guides/a.md#usage) and ![pic](web/docs/pic.png).\n",
    "web/docs/index.md": "# Docs\n\n- [A](guides/a.md)\n- [B](guides/b.md)\n",
    "web/docs/guides/a.md": "# A\n\n## Usage\n\nThen [B's second part](b.md#second-part).\n",
    "web/docs/guides/b.md": "# B\n\n## Second part\n\nBack to [A](a.md) and [home](../index.md).\n",
    "web/docs/pic.png": "\x89PNG",
}


class CheckDocsTest(unittest.TestCase):
    def run_check(self, files):
        root = tempfile.mkdtemp(prefix="pealab-docs-")
        self.addCleanup(shutil.rmtree, root)
        for rel, text in files.items():
            path = os.path.join(root, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        out = os.path.join(root, "out")
        subprocess.run([NODE, RENDER, root, out], check=True, capture_output=True)
        res = subprocess.run([sys.executable, CHECK, root, out], capture_output=True, text=True)
        return res.returncode, res.stdout

    def broken(self, rel, text, expect):
        files = dict(GOOD)
        files[rel] = text
        rc, out = self.run_check(files)
        self.assertEqual(rc, 1, out)
        self.assertIn(expect, out)

    def test_intact_docs_pass(self):
        rc, out = self.run_check(GOOD)
        self.assertEqual(rc, 0, out)

    def test_dead_page_link(self):
        self.broken("web/docs/guides/a.md", "# A\n\n## Usage\n\nSee [C](c.md).\n", "no such file web/docs/guides/c.md")

    def test_dead_anchor(self):
        self.broken("web/docs/guides/a.md", "# A\n\n## Usage\n\nSee [B](b.md#third-part).\n", "no anchor #third-part")

    def test_link_leaving_the_repository(self):
        self.broken("web/docs/guides/a.md", "# A\n\n## Usage\n\n[notes](../../../../elsewhere/x.md)\n", "leaves the repository")

    def test_reference_to_outside_files(self):
        self.broken("web/docs/guides/b.md", "# B\n\n## Second part\n\nAs PLANT.md says. [A](a.md)\n", "outside the repository")

    def test_project_history(self):
        self.broken("web/docs/guides/b.md", "# B\n\n## Second part\n\nFixed in issue 12. [A](a.md)\n", "project history")

    def test_readme_link_outside_the_docs(self):
        # Fine on the repository's web view, dead when the README is served under /docs/.
        files = dict(GOOD, **{"server/x.json": "{}", "README.md": "# demo\n\n[the example](server/x.json)\n"})
        rc, out = self.run_check(files)
        self.assertEqual(rc, 1, out)
        self.assertIn("readme.html: 'server/x.json'", out)

    def test_readme_that_grew_into_an_archive(self):
        self.broken("README.md", "# demo\n" + "line\n" * 300, "keep it a user's path")

    def test_page_missing_from_the_index(self):
        self.broken("web/docs/index.md", "# Docs\n\n- [A](guides/a.md)\n", "does not link web/docs/guides/b.md")


if __name__ == "__main__":
    unittest.main()
