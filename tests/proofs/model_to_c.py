#!/usr/bin/python3
"""Writes a model description (models/<name>.json) as a compiled-in C model.

  model_to_c.py MODEL.json SYMBOL > out.c

The output defines `sbms_model_t SYMBOL` with C99 designated initializers, every number
written through SBMS_R() so that one file serves the double and the float build. The
model is not prepared: a target passes it once through sbms_model_prepare() (which
validates it and normalizes the axes), as with a model from the host loader. A limit the
JSON omits is "unbounded", the largest finite sbms_real, as the host loader does.
Only the fields of DESIGN.md section 3 are read; the JSON must be a valid model.
"""
import json
import sys


def real(x):
    # repr of a Python float always has a '.' or an exponent, so SBMS_R(x) pastes a valid
    # float literal (1e-05f, 100.0f) in the float build
    return f'SBMS_R({float(x)!r})'


def vec(v):
    return '{' + ', '.join(real(x) for x in v) + '}'


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    path, symbol = sys.argv[1], sys.argv[2]
    with open(path, encoding='utf-8') as f:
        m = json.load(f)
    base, links = m['base'], m['links']
    bodies = [base] + links
    inertia = ['{' + ', '.join(real(x) for row in b['inertia'] for x in row) + '}' for b in bodies]
    a = [vec([0.0, 0.0, 0.0])] + [vec(l['a']) for l in links]
    b = [vec(x['b']) for x in bodies]
    unbounded = 'SBMS_REAL_MAX'
    lim = [l.get('limits') for l in links]
    qmin = [real(x['q'][0]) if x and 'q' in x else f'-{unbounded}' for x in lim]
    qmax = [real(x['q'][1]) if x and 'q' in x else unbounded for x in lim]
    qdmax = [real(x['qd']) if x and 'qd' in x else unbounded for x in lim]
    taumax = [real(x['tau']) if x and 'tau' in x else unbounded for x in lim]

    out = sys.stdout
    out.write(f'/* {symbol}: generated from {path} by tests/proofs/model_to_c.py; do not edit. */\n')
    out.write('#include <float.h>\n#include "sbms/model.h"\n\n')
    out.write('#ifdef SBMS_REAL_FLOAT\n#define SBMS_REAL_MAX FLT_MAX\n#else\n'
              '#define SBMS_REAL_MAX DBL_MAX\n#endif\n\n')
    out.write(f'extern sbms_model_t {symbol};\n\n')
    out.write(f'sbms_model_t {symbol} = {{\n')
    out.write(f'    .name = "{m["name"]}",\n')
    out.write(f'    .n = {len(links)},\n')
    out.write(f'    .body_mass = {{{", ".join(real(x["mass"]) for x in bodies)}}},\n')
    out.write('    .body_inertia = {\n        ' + ',\n        '.join(inertia) + '},\n')
    out.write('    .body_a = {' + ', '.join(a) + '},\n')
    out.write('    .body_b = {' + ', '.join(b) + '},\n')
    out.write('    .joint_axis = {' + ', '.join(vec(l['axis']) for l in links) + '},\n')
    out.write('    .joint_limited = {' + ', '.join('1' if x else '0' for x in lim) + '},\n')
    out.write('    .joint_q_min_rad = {' + ', '.join(qmin) + '},\n')
    out.write('    .joint_q_max_rad = {' + ', '.join(qmax) + '},\n')
    out.write('    .joint_qd_max_rad_s = {' + ', '.join(qdmax) + '},\n')
    out.write('    .joint_tau_max_Nm = {' + ', '.join(taumax) + '},\n')
    out.write('};\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
