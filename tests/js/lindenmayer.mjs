// Grammars of the textbook dialect written once for lindenmayer.js (its
// productions are JavaScript functions), for crates/sylva/tests/lindenmayer_js.rs.
// Usage: node lindenmayer.mjs NAME ITERATIONS; prints the derived string as
// the book writes it (`A(1,10)[+F(0.5)]`). With a third argument `--time`,
// prints instead the module count and the rewriting time, the best of 5 runs.
import LSystem from 'lindenmayer';

const m = (symbol, ...params) => ({ symbol, params });
const p = (part) => part.params || [];

const grammars = {
  // ABOP fig. 2.6 a (Honda's monopodial tree).
  honda: () => {
    const [r1, r2, a0, a2, d, wr] = [0.9, 0.6, 45, 45, 137.5, 0.707];
    return new LSystem({
      axiom: [m('A', 1, 10)],
      productions: {
        A: ({ part }) => { const [l, w] = p(part); return [m('!', w), m('F', l), m('['), m('&', a0), m('B', l * r2, w * wr), m(']'), m('/', d), m('A', l * r1, w * wr)]; },
        B: ({ part }) => { const [l, w] = p(part); return [m('!', w), m('F', l), m('['), m('-', a2), m('$'), m('C', l * r2, w * wr), m(']'), m('C', l * r1, w * wr)]; },
        C: ({ part }) => { const [l, w] = p(part); return [m('!', w), m('F', l), m('['), m('+', a2), m('$'), m('B', l * r2, w * wr), m(']'), m('B', l * r1, w * wr)]; },
      },
    });
  },
  // ABOP section 1.10's example: conditions pick the rule.
  conditions: () => new LSystem({
    axiom: [m('B', 2), m('A', 4, 4)],
    productions: {
      A: { successors: [
        { condition: ({ part }) => p(part)[1] <= 3, successor: ({ part }) => { const [x, y] = p(part); return [m('A', x * 2, x + y)]; } },
        { condition: ({ part }) => p(part)[1] > 3, successor: ({ part }) => { const [x, y] = p(part); return [m('B', x), m('A', x / y, 0)]; } },
      ] },
      B: { successors: [
        { condition: ({ part }) => p(part)[0] < 1, successor: () => [m('C')] },
        { condition: ({ part }) => p(part)[0] >= 1, successor: ({ part }) => [m('B', p(part)[0] - 1)] },
      ] },
    },
  }),
  // A signal moving up a bracketed plant by a left context (skips branches,
  // steps out of them), `+` and `-` ignored.
  signal: () => new LSystem({
    axiom: [m('B', 1), m('A', 1), m('['), m('+'), m('A', 2), m('A', 3), m(']'), m('['), m('-'), m('A', 4), m('['), m('+'), m('A', 5), m(']'), m('A', 6), m(']'), m('A', 7), m('A', 8)],
    ignoredSymbols: '+-',
    productions: {
      'B<A': ({ part }) => [m('B', p(part)[0] + 1)],
      B: ({ part }) => [m('A', p(part)[0] * 2)],
    },
  }),
  // A right context that skips a branch, and one inside a branch.
  right: () => new LSystem({
    axiom: [m('X', 0), m('Y', 0), m('['), m('+'), m('X', 0), m('Y', 0), m(']'), m('X', 0), m('['), m('-'), m('Y', 0), m(']'), m('Y', 0)],
    ignoredSymbols: '+-',
    productions: {
      'X>Y': ({ part }) => [m('X', p(part)[0] + 1), m('Y', 0)],
      Y: ({ part }) => [m('Y', p(part)[0] + 1)],
    },
  }),
  // A right context at the end of a branch: lindenmayer.js looks past the `]`.
  past: () => new LSystem({
    axiom: [m('['), m('A', 1), m(']'), m('B', 0)],
    ignoredSymbols: '+-',
    productions: {
      'A>B': ({ part }) => [m('Z', p(part)[0])],
    },
  }),
};

const [name, n, time] = process.argv.slice(2);
if (!grammars[name]) {
  console.error(`unknown grammar ${name}; known: ${Object.keys(grammars).join(', ')}`);
  process.exit(2);
}
if (time === '--time') {
  let best = Infinity;
  let modules = 0;
  for (let run = 0; run < 5; run++) {
    const l = grammars[name]();
    const t0 = performance.now();
    l.iterate(Number(n));
    best = Math.min(best, performance.now() - t0);
    modules = l.getRaw().length;
  }
  console.log(`${modules} modules in ${best.toFixed(1)} ms: ${(modules / best / 1e3).toFixed(2)} M modules/s`);
  process.exit(0);
}
const l = grammars[name]();
l.iterate(Number(n));
const text = l.getRaw().map((x) => {
  const s = x.symbol ?? x;
  const v = (x.params || []);
  return v.length ? `${s}(${v.join(',')})` : s;
}).join('');
console.log(text);
