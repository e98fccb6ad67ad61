#!/usr/bin/env python3
"""Where the instructions of a Whitted viewer frame go (docs/design.md, "The interactive hot path").

callgrind charges an inlined function's instructions to the function it was inlined into; this
charges every instruction to its whole inline chain instead (`addr2line -i` on the line tables
that release builds carry), then sums them by part of the Whitted path.

Usage:
  valgrind --tool=callgrind --dump-instr=yes --callgrind-out-file=target/frame.cg \\
      target/release/prism view --headless --frames 1 --threads 1
  bench/frame_profile.py target/frame.cg target/release/prism            # the parts
  bench/frame_profile.py target/frame.cg target/release/prism --tree Whitted::trace 3 1000000
      # the cost by inline chain under a function, to a depth, above a floor
Counts only the binary's own instructions (not libc's `expf`, `memset`).
"""
import collections
import re
import subprocess
import sys


def self_costs(callgrind_out, binary):
    """Instructions per address of `binary`: its own code, calls' inclusive costs skipped."""
    names, cost = {}, collections.Counter()
    obj, addr, after_call = None, 0, False
    name = binary.split('/')[-1]
    for line in open(callgrind_out):
        if line.startswith(('ob=', 'cob=')):
            m = re.match(r'c?ob=\((\d+)\)(?: (.*))?', line.strip())
            if m and m.group(2):
                names[m.group(1)] = m.group(2)
            if line.startswith('ob='):
                obj = names.get(m.group(1)) if m else None
            continue
        if line.startswith('calls='):
            after_call = True
            continue
        if not line or line[0] not in '+-*0123456789':
            continue
        fields = line.split()
        a = fields[0]
        if a.startswith('0x'):
            addr = int(a, 16)
        elif a[0] == '+':
            addr += int(a[1:])
        elif a[0] == '-':
            addr -= int(a[1:])
        if after_call:  # the inclusive cost of a call, not this address's own
            after_call = False
            continue
        if obj and obj.endswith(name) and len(fields) >= 3:
            cost[addr] += int(fields[2])
    return cost


def inline_chains(binary, addrs):
    """Per address, its inline chain outermost first: [(function, file:line), ...]."""
    command = ['addr2line', '-a', '-f', '-i', '-C', '-e', binary] + [hex(a) for a in addrs]
    out = subprocess.run(command, capture_output=True, text=True).stdout.splitlines()
    chains, cur, i = {}, None, 0
    while i < len(out):
        if out[i].startswith('0x'):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        loc = out[i + 1].split('/src/')[-1] if i + 1 < len(out) else ''
        chains[cur].append((re.sub(r'<.*>', '', out[i]), loc))
        i += 2
    return {a: list(reversed(c)) for a, c in chains.items()}


def part(chain):
    """The part of the Whitted path an instruction belongs to."""
    top = chain[0][0] if chain else '?'
    has = lambda s: any(s in f for f, _ in chain)
    if 'render_plain' in top or 'camera_rays' in top or (
            has('render_plain') and not has('Whitted')):
        return 'camera rays, pixel loop'
    if 'Whitted::direct_diffuse' in top:
        return 'shadow-ray queries (any_hit)' if has('any_hit') else 'direct light'
    if 'Whitted::trace' in top:
        for key, label in (('closest_hit', 'closest-hit queries'), ('surface', 'World::surface'),
                           ('albedo', 'albedo, textures'), ('dielectric', 'dielectric and mirror'),
                           ('beer', 'dielectric and mirror')):
            if has(key):
                return label
        return 'trace bookkeeping'
    if any(s in top for s in ('fresnel_reflection', 'reflected', 'refract', 'admit')):
        return 'dielectric and mirror'
    if 'tri4' in top or 'triangle_bvh8' in top:
        return 'triangle kernels'
    return 'other (scene set-up, threads, ...)'


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    cg, binary = sys.argv[1], sys.argv[2]
    cost = self_costs(cg, binary)
    chains = inline_chains(binary, sorted(cost))
    if len(sys.argv) >= 7 and sys.argv[3] == '--tree':
        top, depth, floor = sys.argv[4], int(sys.argv[5]), int(sys.argv[6])
        tree = collections.Counter()
        for a, c in cost.items():
            chain = chains.get(a, [])
            starts = [i for i, (f, _) in enumerate(chain) if top in f]
            if starts:
                chain = chain[starts[0]:]
                for d in range(1, min(depth, len(chain)) + 1):
                    tree[tuple(f.split('::')[-1] + '@' + l for f, l in chain[:d])] += c
        for key in sorted(tree):
            if tree[key] >= floor:
                print('%12d %s%s' % (tree[key], '  ' * (len(key) - 1), key[-1]))
        return
    parts = collections.Counter()
    for a, c in cost.items():
        parts[part(chains.get(a, []))] += c
    total = sum(parts.values())
    for label, c in parts.most_common():
        print('%12d %5.1f%%  %s' % (c, 100 * c / total, label))
    print('%12d         in the binary' % total)


if __name__ == '__main__':
    main()
