"""The user docs served by the real server under /docs/: the rendered home with a navigation that
links every page, pages rewritten to link each other as HTML, the raw Markdown and the images
beside them, and nothing else of the source tree."""
import os
import re
import unittest

from harness import Server

DOCS = os.path.join(os.path.dirname(__file__), "..", "..", "..", "web", "docs")


def pages():
    for root, _, files in os.walk(DOCS):
        for f in files:
            if f.endswith(".md"):
                yield os.path.relpath(os.path.join(root, f), DOCS).replace(os.sep, "/")


class DocsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server().start()

    @classmethod
    def tearDownClass(cls):
        cls.server.cleanup()

    def get(self, path):
        status, body, headers = self.server.request("GET", path, raw=True)
        return status, {k.lower(): v for k, v in headers.items()}, body

    def test_home_is_html_with_a_nav_to_every_page(self):
        status, headers, body = self.get("/docs/")
        self.assertEqual(status, 200)
        self.assertTrue(headers["content-type"].startswith("text/html"), headers["content-type"])
        html = body.decode()
        self.assertIn("<nav", html)
        self.assertIn("<h1", html)
        hrefs = set(re.findall(r'href="([^"#]+)', html))
        for page in pages():
            if page != "index.md":
                self.assertIn(page.replace(".md", ".html"), hrefs, f"the docs home does not link {page}")
        self.assertIn("readme.html", hrefs)

    def test_bare_docs_redirects_to_the_home(self):
        status, headers, _ = self.get("/docs")
        self.assertEqual(status, 301)
        self.assertEqual(headers["location"], "/docs/")

    def test_every_page_is_served_and_links_pages_not_markdown(self):
        for page in list(pages()) + ["readme.md"]:
            html_path = "/docs/" + page.replace(".md", ".html")
            status, headers, body = self.get(html_path)
            self.assertEqual(status, 200, html_path)
            self.assertTrue(headers["content-type"].startswith("text/html"), html_path)
            html = body.decode()
            # Relative links between pages point at rendered pages, never at the .md sources
            # (the raw-source link in the footer is the one exception, and it names its own file).
            own = os.path.basename(page)
            for href in re.findall(r'href="([^"]+)"', html):
                if re.match(r"^[a-z]+:", href) or href.startswith("#"):
                    continue
                target = href.split("#")[0]
                if target.endswith(".md"):
                    self.assertEqual(target, own, f"{html_path} links the Markdown {href}")

    def test_a_guide_links_its_neighbours_as_html(self):
        status, _, body = self.get("/docs/guides/headless.html")
        self.assertEqual(status, 200)
        html = body.decode()
        self.assertIn('href="../reference/api.html"', html)
        # Heading ids, GitHub style, so anchors written in the sources resolve.
        self.assertRegex(html, r'<h2 id="without-a-server-pealab-run">')

    def test_raw_markdown_and_images_are_served(self):
        status, headers, body = self.get("/docs/guides/dashboard.md")
        self.assertEqual(status, 200)
        self.assertTrue(headers["content-type"].startswith("text/plain"), headers["content-type"])
        with open(os.path.join(DOCS, "guides", "dashboard.md"), "rb") as f:
            self.assertEqual(body, f.read())
        status, headers, body = self.get("/docs/compare.png")
        self.assertEqual(status, 200)
        self.assertEqual(headers["content-type"], "image/png")
        self.assertEqual(body[:8], b"\x89PNG\r\n\x1a\n")

    def test_readme_page_points_into_the_docs(self):
        status, _, body = self.get("/docs/readme.html")
        self.assertEqual(status, 200)
        html = body.decode()
        self.assertIn('href="guides/dashboard.html"', html)
        self.assertIn('src="compare.png"', html)

    def test_nothing_else_is_reachable(self):
        for path in ("/docs/missing.html", "/docs/guides/", "/docs/../README.md", "/docs/%2e%2e/CMakeLists.txt",
                     "/docs/../vendor/uPlot.esm.js/x", "/docs/.stamp", "/docs/../../etc/passwd"):
            status, _, body = self.get(path)
            self.assertEqual(status, 404, path)
            self.assertNotIn(b"root:", body)

    def test_dashboard_header_links_the_docs(self):
        status, _, body = self.get("/")
        self.assertEqual(status, 200)
        self.assertIn(b'href="docs/"', body)


if __name__ == "__main__":
    unittest.main()
