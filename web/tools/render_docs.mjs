// Renders the user docs (web/docs/**/*.md, and the repository's README.md as readme.html) to
// static HTML pages with a navigation bar, for `pealab serve` to answer under /docs/.
//
//   node web/tools/render_docs.mjs REPO_ROOT OUT_DIR
//
// Markdown is parsed by marked (pinned in web/package.json) with GitHub-style heading ids, so an
// anchor that works on the repository's web view works here too. Relative links are rewritten
// for the served tree: a page's `x.md` becomes `x.html`, README.md's `web/docs/...` becomes
// `...`, images and other files keep their path (the server answers them from web/docs/). The
// navigation follows the order (and the words) of the links in web/docs/index.md; pages it does
// not link come last. Each page links its raw Markdown (`x.md`). A link that leaves the docs
// tree is kept as written; tests/docs/check_docs.py fails on it.
import fs from 'node:fs';
import path from 'node:path';

import { Marked } from 'marked';
import { gfmHeadingId } from 'marked-gfm-heading-id';

const [repoArg, outArg] = process.argv.slice(2);
if (!repoArg || !outArg) {
  console.error('usage: node render_docs.mjs REPO_ROOT OUT_DIR');
  process.exit(2);
}
const repo = path.resolve(repoArg);
const docs = path.join(repo, 'web', 'docs');
const out = path.resolve(outArg);

/** Every .md under web/docs, as paths relative to it with '/' separators, sorted. */
function listPages(dir, prefix = '') {
  const pages = [];
  for (const e of fs.readdirSync(dir, { withFileTypes: true }).sort((a, b) => a.name.localeCompare(b.name))) {
    if (e.name.startsWith('.')) continue;
    const rel = prefix + e.name;
    if (e.isDirectory()) pages.push(...listPages(path.join(dir, e.name), rel + '/'));
    else if (e.name.endsWith('.md')) pages.push(rel);
  }
  return pages;
}

// A page: its source file, the served path of its HTML (relative to /docs/) and of its raw source.
const pages = listPages(docs).map((rel) => ({ src: path.join(docs, rel), html: rel.replace(/\.md$/, '.html'), raw: rel }));
pages.push({ src: path.join(repo, 'README.md'), html: 'readme.html', raw: null });

const escapeHtml = (s) => s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;').replace(/"/g, '&quot;');
const titleOf = (text, fallback) => {
  const m = /^#\s+(.+)$/m.exec(text);
  return m ? m[1].replace(/`/g, '').trim() : fallback;
};

/** The served path (relative to /docs/) of a repository file, or null when it is not served. */
function servedPath(abs) {
  if (abs === path.join(repo, 'README.md')) return 'readme.html';
  const rel = path.relative(docs, abs);
  if (rel.startsWith('..') || path.isAbsolute(rel)) return null;
  const posix = rel.split(path.sep).join('/');
  return posix.endsWith('.md') ? posix.replace(/\.md$/, '.html') : posix;
}

/** href as written in `page`'s source -> href relative to the page's served location. */
function rewrite(href, page) {
  if (!href || /^[a-z][a-z0-9+.-]*:/i.test(href) || href.startsWith('#') || href.startsWith('/')) return href;
  const hash = href.indexOf('#');
  const target = hash < 0 ? href : href.slice(0, hash);
  const frag = hash < 0 ? '' : href.slice(hash);
  const abs = path.resolve(path.dirname(page.src), decodeURI(target));
  const served = servedPath(abs);
  if (served === null) return href;  // leaves the docs: kept as written, the checker reports it
  const from = path.posix.dirname(page.html);
  let rel = path.posix.relative(from, served);
  if (rel === '') rel = path.posix.basename(served);
  return encodeURI(rel) + frag;
}

const titles = new Map(pages.map((p) => [p.html, titleOf(fs.readFileSync(p.src, 'utf8'), p.html)]));

// The navigation: index first, then the order index.md links its pages in, then the rest.
const indexSrc = fs.readFileSync(path.join(docs, 'index.md'), 'utf8');
const navOrder = ['index.html'];
const navLabels = new Map([['index.html', 'Docs home'], ['readme.html', 'README']]);
for (const m of indexSrc.matchAll(/\[([^\]]+)\]\(([^)\s]+\.md)(#[^)]*)?\)/g)) {
  const served = servedPath(path.resolve(docs, m[2]));
  if (!served || navOrder.includes(served) || !titles.has(served)) continue;
  navOrder.push(served);
  navLabels.set(served, m[1].replace(/`/g, ''));  // the index's own words for the page
}
for (const p of pages) if (!navOrder.includes(p.html)) navOrder.push(p.html);
const section = (html) => (html.includes('/') ? html.split('/')[0] : '');
const sectionNames = { '': 'pealab', guides: 'Guides', reference: 'Reference', design: 'Design', results: 'Results' };

function nav(current) {
  const groups = [];
  for (const html of navOrder) {
    const s = section(html);
    let g = groups.find((x) => x.s === s);
    if (!g) groups.push((g = { s, items: [] }));
    g.items.push(html);
  }
  const from = path.posix.dirname(current);
  const link = (html) => {
    let rel = path.posix.relative(from, html);
    if (rel === '') rel = path.posix.basename(html);
    const label = navLabels.get(html) ?? titles.get(html);
    const cur = html === current ? ' aria-current="page"' : '';
    return `<li><a href="${encodeURI(rel)}"${cur}>${escapeHtml(label)}</a></li>`;
  };
  return groups
    .map((g) => `<h2>${escapeHtml(sectionNames[g.s] ?? g.s)}</h2>\n<ul>${g.items.map(link).join('')}</ul>`)
    .join('\n');
}

const style = `
:root { color-scheme: light dark; --fg: #1d2430; --bg: #fff; --muted: #5b6677; --line: #d9dee6; --code: #f3f5f8; --link: #1558b0; }
@media (prefers-color-scheme: dark) { :root { --fg: #e3e7ee; --bg: #151a21; --muted: #9aa5b5; --line: #2c3440; --code: #1e252f; --link: #7fb0ff; } }
* { box-sizing: border-box; }
body { margin: 0; font: 16px/1.55 system-ui, -apple-system, "Segoe UI", sans-serif; color: var(--fg); background: var(--bg); display: flex; min-height: 100vh; }
nav { flex: 0 0 16rem; padding: 1rem 1.2rem; border-right: 1px solid var(--line); font-size: 0.92rem; }
nav h2 { font-size: 0.8rem; text-transform: uppercase; letter-spacing: 0.05em; color: var(--muted); margin: 1.2rem 0 0.3rem; }
nav ul { list-style: none; margin: 0; padding: 0; }
nav li { margin: 0.15rem 0; }
nav a[aria-current] { font-weight: 600; }
nav .home { font-weight: 700; font-size: 1.1rem; }
main { flex: 1; min-width: 0; max-width: 60rem; padding: 1rem 2rem 3rem; }
a { color: var(--link); }
code, pre { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: 0.88em; background: var(--code); border-radius: 4px; }
code { padding: 0.05em 0.3em; }
pre { padding: 0.7rem 0.9rem; overflow-x: auto; line-height: 1.4; }
pre code { padding: 0; background: none; }
table { border-collapse: collapse; display: block; overflow-x: auto; margin: 1rem 0; font-size: 0.92rem; }
th, td { border: 1px solid var(--line); padding: 0.3rem 0.55rem; vertical-align: top; }
th { background: var(--code); }
blockquote { margin: 1rem 0; padding: 0.2rem 1rem; border-left: 4px solid var(--line); color: var(--muted); }
img { max-width: 100%; }
footer { margin-top: 3rem; color: var(--muted); font-size: 0.85rem; }
@media (max-width: 48rem) { body { display: block; } nav { border-right: none; border-bottom: 1px solid var(--line); } main { padding: 1rem; } }
`;

fs.mkdirSync(out, { recursive: true });
for (const page of pages) {
  const marked = new Marked();
  marked.use(gfmHeadingId());
  marked.use({
    walkTokens(token) {
      if (token.type === 'link' || token.type === 'image') token.href = rewrite(token.href, page);
    },
  });
  const body = marked.parse(fs.readFileSync(page.src, 'utf8'));
  const from = path.posix.dirname(page.html);
  const up = from === '.' ? '' : '../'.repeat(from.split('/').length);
  const raw = page.raw ? `<a href="${encodeURI(path.posix.basename(page.raw))}">Markdown source</a> · ` : '';
  const html = `<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="icon" href="${up}../favicon.svg" type="image/svg+xml">
<title>${escapeHtml(titles.get(page.html))}${page.html === 'index.html' ? '' : ' · pealab docs'}</title>
<style>${style}</style>
</head>
<body>
<nav aria-label="Documentation">
<a class="home" href="${up}../">pealab</a> <span>· <a href="${up}index.html">docs</a></span>
${nav(page.html)}
</nav>
<main>
${body}
<footer>${raw}<a href="${up}../">Dashboard</a></footer>
</main>
</body>
</html>
`;
  const dest = path.join(out, ...page.html.split('/'));
  fs.mkdirSync(path.dirname(dest), { recursive: true });
  // Write only when changed, so the build tool sees a stable tree.
  if (!fs.existsSync(dest) || fs.readFileSync(dest, 'utf8') !== html) fs.writeFileSync(dest, html);
}
// Pages removed from the sources leave no stale HTML behind.
const wanted = new Set(pages.map((p) => path.join(out, ...p.html.split('/'))));
const sweep = (dir) => {
  for (const e of fs.readdirSync(dir, { withFileTypes: true })) {
    const p = path.join(dir, e.name);
    if (e.isDirectory()) sweep(p);
    else if (e.name.endsWith('.html') && !wanted.has(p)) fs.rmSync(p);
  }
};
sweep(out);
fs.writeFileSync(path.join(out, '.stamp'), '');
console.log(`docs: ${pages.length} pages rendered into ${path.relative(repo, out) || out}`);
