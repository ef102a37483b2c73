"""Checks the user docs as sources and as rendered pages. Python 3 standard library only.

    python3 check_docs.py REPO_ROOT RENDERED_DIR

Fails (exit 1, one line per problem) when
- a relative link or image in README.md or web/docs/**/*.md leaves the repository or names a file
  that does not exist;
- a rendered page (RENDERED_DIR, made by web/tools/render_docs.mjs) links a page, a file or an
  anchor the server would not answer: every relative href and src must land on a rendered page
  (and an id in it) or on a file under web/docs/, or be the dashboard ("/", its icon);
- a page of web/docs/ is not rendered, or not linked from web/docs/index.md;
- the docs point at files outside the repository (design notes, the paper's folder) or carry the
  project's history (issue numbers, "last session");
- the README grows past 300 lines: it is a user's path, the rest belongs in web/docs/.
"""
import html.parser
import os
import posixpath
import re
import sys
import urllib.parse

REPO, OUT = (os.path.abspath(a) for a in sys.argv[1:3])
DOCS = os.path.join(REPO, "web", "docs")
problems = []

LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
OUTSIDE = re.compile(r"\.\./shared|shared/(design|paper|tools)|PLANT\.md|ARCHITECTURE\.md")
HISTORY = re.compile(r"\bissues? #?\d+\b|\blast session\b", re.IGNORECASE)
FENCE = re.compile(r"^(```|~~~).*?^\1", re.MULTILINE | re.DOTALL)


def md_sources():
    yield os.path.join(REPO, "README.md")
    for root, dirs, files in os.walk(DOCS):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for f in sorted(files):
            if f.endswith(".md"):
                yield os.path.join(root, f)


def rel(p):
    return os.path.relpath(p, REPO)


# 1. Sources: links stay in the repository and name existing files; no outside refs, no history.
pages = []
for src in md_sources():
    text = open(src, encoding="utf-8").read()
    if src != os.path.join(REPO, "README.md"):
        pages.append(os.path.relpath(src, DOCS).replace(os.sep, "/"))
    for n, line in enumerate(text.split("\n"), 1):
        if OUTSIDE.search(line):
            problems.append(f"{rel(src)}:{n}: refers to a file outside the repository: {OUTSIDE.search(line).group(0)}")
        if HISTORY.search(line):
            problems.append(f"{rel(src)}:{n}: project history in user docs: {HISTORY.search(line).group(0)!r}")
    for m in LINK.finditer(FENCE.sub("", text)):
        href = m.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", href, re.I) or href.startswith("#"):
            continue
        target = urllib.parse.unquote(href.split("#", 1)[0])
        path = os.path.normpath(os.path.join(os.path.dirname(src), target))
        if os.path.commonpath([path, REPO]) != REPO:
            problems.append(f"{rel(src)}: link {href!r} leaves the repository")
        elif not os.path.exists(path):
            problems.append(f"{rel(src)}: link {href!r}: no such file {rel(path)}")


readme_lines = open(os.path.join(REPO, "README.md"), encoding="utf-8").read().count("\n")
if readme_lines > 300:
    problems.append(f"README.md: {readme_lines} lines; keep it a user's path (<= 300) and move the rest to web/docs/")

# 2. Rendered pages: every relative href/src is answered by the server, anchors included.
class Page(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids, self.refs = set(), []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        for k in ("href", "src"):
            if a.get(k) is not None:
                self.refs.append(a[k])


rendered = {}
for root, _, files in os.walk(OUT):
    for f in files:
        if f.endswith(".html"):
            p = Page()
            full = os.path.join(root, f)
            p.feed(open(full, encoding="utf-8").read())
            rendered[os.path.relpath(full, OUT).replace(os.sep, "/")] = p

for page in pages:
    if page.replace(".md", ".html") not in rendered:
        problems.append(f"web/docs/{page}: not rendered into {OUT}")
if "readme.html" not in rendered:
    problems.append("README.md: not rendered (readme.html)")

for name, p in sorted(rendered.items()):
    url = "/docs/" + name
    for ref in p.refs:
        if re.match(r"^[a-z][a-z0-9+.-]*:", ref, re.I):
            continue
        parts = urllib.parse.urlsplit(urllib.parse.urljoin(url, ref))
        target, frag = urllib.parse.unquote(parts.path), urllib.parse.unquote(parts.fragment)
        if target in ("/", "/favicon.svg"):
            continue  # the dashboard and its icon
        if target == "/docs/" or target.endswith("/"):
            target += "index.html"
        if not target.startswith("/docs/"):
            problems.append(f"{name}: {ref!r} points outside /docs/ ({target})")
            continue
        inner = posixpath.normpath(target[len("/docs/"):])
        if inner.endswith(".html"):
            if inner not in rendered:
                problems.append(f"{name}: {ref!r}: no rendered page {inner}")
            elif frag and frag not in rendered[inner].ids:
                problems.append(f"{name}: {ref!r}: no anchor #{frag} in {inner}")
        elif not os.path.isfile(os.path.join(DOCS, inner)):
            problems.append(f"{name}: {ref!r}: no file web/docs/{inner}")
        elif frag:
            problems.append(f"{name}: {ref!r}: an anchor into a non-HTML file")

# 3. The docs home links every page.
index = open(os.path.join(DOCS, "index.md"), encoding="utf-8").read()
linked = {posixpath.normpath(urllib.parse.unquote(m.group(1).split("#")[0])) for m in LINK.finditer(index)}
for page in pages:
    if page != "index.md" and page not in linked:
        problems.append(f"web/docs/index.md: does not link web/docs/{page}")

for line in problems:
    print(line)
print(f"check_docs: {len(pages)} pages, {len(rendered)} rendered, {len(problems)} problem(s)")
sys.exit(1 if problems else 0)
