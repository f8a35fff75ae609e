#!/usr/bin/python3
"""Checks the JSON summary of one sbms-sil run (as `make test-cross` makes under qemu).

  check_sil.py SUMMARY.json [--compare HOST_SUMMARY.json]

Passes iff every exchange went through and was understood: the plant applied one command
per step with none rejected, ignored or undecodable; the controller decoded every state,
saw no fault, had no law failure and no publish error; and the conserved quantities held
(momentum drift below 1e-9 relative, energy balance below 1e-6 J). With --compare, also
prints whether the state and command hashes equal those of another run (e.g. the host's);
a difference is reported, not failed, since libm may round differently on another target.
Exit status 0 iff the checks passed.
"""
import argparse
import json
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('summary')
    ap.add_argument('--compare')
    args = ap.parse_args()
    with open(args.summary, encoding='utf-8') as f:
        s = json.loads(f.read().strip().splitlines()[-1])
    p, c = s['plant'], s['controller']
    checks = [
        ('plant steps', p['steps'] > 0),
        ('one command applied per step', p['commands_applied'] == p['steps']),
        ('no command rejected, ignored or undecodable',
         p['commands_rejected'] == 0 and p['commands_ignored'] == 0 and p['commands_undecodable'] == 0),
        ('no publish error', p['publish_errors'] == 0 and c['publish_errors'] == 0),
        ('every state decoded', c['states_undecodable'] == 0 and c['states_received'] >= p['steps']),
        ('no fault, no law failure', c['faults_seen'] == 0 and c['controller']['law_failures'] == 0),
        ('goal accepted', c['controller']['goals_accepted'] >= 1),
        ('momentum conserved (rel. drift < 1e-9)',
         p['momentum_drift_linear_rel'] < 1e-9 and p['momentum_drift_angular_rel'] < 1e-9),
        ('energy balance (< 1e-6 J)', abs(p['energy_balance_error_J']) < 1e-6),
    ]
    ok = True
    for name, passed in checks:
        print(f'  {"ok  " if passed else "FAIL"} {name}')
        ok = ok and passed
    print(f'sbms-sil ({s["transport"]}): {p["steps"]} steps, {c["commands_sent"]} commands, '
          f'wall {s["wall_s"]:.2f} s, real-time factor {s["realtime_factor"]}, '
          f'momentum drift {p["momentum_drift_linear_rel"]:.1e} / {p["momentum_drift_angular_rel"]:.1e} rel, '
          f'state hash {p["state_hash"]}, command hash {c["command_hash"]}')
    if args.compare:
        with open(args.compare, encoding='utf-8') as f:
            h = json.loads(f.read().strip().splitlines()[-1])
        same = (h['plant']['state_hash'] == p['state_hash']
                and h['controller']['command_hash'] == c['command_hash'])
        print(f'  hashes {"equal to" if same else "differ from"} {args.compare}')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
