// TeX to SVG for the handouts, at build time (no MathJax in the pages, no network).
//
// stdin:  {"pages": [[[tex, display, numbered], ...], ...], "chapters": ["5", ...]}
//         one list of expressions per page; a "numbered" display equation gets the tag
//         (N.k), N the page's chapter ("chapters", default none) and k its order; \label
//         and \eqref work across a page's expressions; an explicit \tag{N.k} keeps its
//         number and the automatic ones go on after it (a second pass when a page refers
//         to a label before the equation that sets it).
//         (with --lines: one request per line, one answer per line, one process for a build)
// stdout: {"css": "...", "pages": [{"math": [html, ...], "defs": "<svg ...>", "errors": [[i, msg], ...]}]}
//
// MathJax 3 (mathjax-full, the version JupyterLab 4 uses) with every TeX package, so
// aligned, bmatrix, cases and the rest lay out as in JupyterLab. One SVG font cache per
// page ("global"): each glyph's path is stored once, in a hidden <svg> the page starts
// with, and every expression refers to it with <use>. Assistive MathML is kept beside each
// SVG so the text layer (search, PDF text, screen readers) has the symbols.

const { mathjax } = require('mathjax-full/js/mathjax.js');
const { TeX } = require('mathjax-full/js/input/tex.js');
const { SVG } = require('mathjax-full/js/output/svg.js');
const { liteAdaptor } = require('mathjax-full/js/adaptors/liteAdaptor.js');
const { RegisterHTMLHandler } = require('mathjax-full/js/handlers/html.js');
const { AssistiveMmlHandler } = require('mathjax-full/js/a11y/assistive-mml.js');
const { AllPackages } = require('mathjax-full/js/input/tex/AllPackages.js');

// noerrors/noundefined would hide mistakes; autoload/require only matter in a browser.
const SKIP = new Set(['noerrors', 'noundefined', 'autoload', 'require']);

// Wrap a numbered display in an equation environment unless it numbers itself.
const OWN = /\\(tag|notag|nonumber)\b|\\begin\{(equation|align|gather|multline|flalign|alignat)\*?\}/;
function numberedSource(src) {
  return OWN.test(src) ? src : `\\begin{equation}${src}\\end{equation}`;
}

// An explicit \tag{N.k} of this page's chapter N (the markup tools/equation_tags.py
// writes, which JupyterLab shows too): the automatic numbers go on after k, so that an
// untagged equation after it never repeats a number.
function explicitNumber(src, chapter) {
  const prefix = chapter ? `${chapter.replace(/\./g, '\\.')}\\.` : '';
  const m = src.match(new RegExp(`\\\\tag\\{\\s*${prefix}(\\d+)\\s*\\}`));
  return m ? Number(m[1]) : 0;
}

// The TeX and SVG jax are made once per process: a --lines server typesets every page of
// a build with one set-up (the package configuration is most of a small request's time).
let chapter = '';
let jax = null;
function setup() {
  const adaptor = liteAdaptor();
  AssistiveMmlHandler(RegisterHTMLHandler(adaptor));
  const tex = new TeX({
    packages: AllPackages.filter((p) => !SKIP.has(p)),
    formatError: (jax, err) => { throw err; },
    tags: 'ams',
    tagformat: {
      number: (n) => (chapter ? `${chapter}.${n}` : String(n)),
      id: (id) => 'eq-' + id.replace(/[^\w-]/g, '_'),
    },
  });
  const svg = new SVG({ fontCache: 'global' });
  const html = mathjax.document('', { InputJax: tex, OutputJax: svg });
  const css = adaptor.textContent(svg.styleSheet(html));
  return { adaptor, tex, svg, html, css };
}

function main(request) {
  jax = jax || setup();
  const { adaptor, tex, svg, html, css } = jax;
  const chapters = request.chapters || [];
  const pages = request.pages.map((exprs, p) => {
    svg.fontCache.clearCache();
    chapter = chapters[p] || '';
    const convert = (src, display, numbered) => html.convert(
      display && numbered ? numberedSource(src) : src,
      { display: !!display, em: 16, ex: 8, containerWidth: 80 * 16 });
    tex.reset(0);
    const errors = [];
    const tags = tex.parseOptions.tags;
    const math = exprs.map(([src, display, numbered], i) => {
      try {
        const out = adaptor.outerHTML(convert(src, display, numbered));
        const k = display && numbered ? explicitNumber(src, chapter) : 0;
        if (k > tags.counter) tags.counter = tags.allCounter = k;
        return out;
      } catch (err) {
        errors.push([i, String(err.message || err)]);
        return null;
      }
    });
    // A reference to a label set later on the page: once every label is known, convert
    // again the expressions that refer without numbering or labelling anything.
    exprs.forEach(([src, display, numbered], i) => {
      if (math[i] === null || !/\\(eq)?ref\b/.test(src)) return;
      if (/\\label\b/.test(src) || (display && numbered)) return;
      math[i] = adaptor.outerHTML(convert(src, display, numbered));
    });
    const defs = adaptor.outerHTML(svg.fontCache.getCache());
    return {
      math,
      defs: `<svg id="MJX-SVG-global-cache" style="display: none" xmlns="http://www.w3.org/2000/svg">${defs}</svg>`,
      errors,
    };
  });
  return { css, pages };
}

if (process.argv.includes('--lines')) {
  // one request per line in, one answer per line out, until stdin closes
  const lines = require('readline').createInterface({ input: process.stdin, terminal: false });
  lines.on('line', (line) => {
    if (line.trim()) process.stdout.write(JSON.stringify(main(JSON.parse(line))) + '\n');
  });
} else {
  let input = '';
  process.stdin.setEncoding('utf8');
  process.stdin.on('data', (chunk) => { input += chunk; });
  process.stdin.on('end', () => {
    process.stdout.write(JSON.stringify(main(JSON.parse(input))));
  });
}
