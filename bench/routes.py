#!/usr/bin/env python3
"""Seeded random open routes for the peer-controller benchmark (docs/benchmark.md, "Random open
routes"; bench/tracking --routes N --seed S). Standard library only.

A route is a sequence of straights, clothoids (curvature linear in arc length) and arcs of
constant curvature, starting and ending on a straight, its curvature within the steering limit
|kappa| <= tan(steer_fraction * steer_max) / wheelbase of the base scenario (configs/car-loop.json).
Its speed is capped by the lateral acceleration, v <= sqrt(a_lat_max / |kappa|), below a cruise speed
drawn per route (and below the scenario's speed limit), with |dv/dt| <= accel_max (a forward and
a backward pass). It is written as waypoints every ~0.5 m in the CSV format of
configs/paths/car-loop.csv (x_m,y_m,speed_mps), and as a scenario: the base scenario with that
open path as its reference, a duration covering the route and a small drawn initial error.

Usage: python3 bench/routes.py SEED [--out DIR] [--config configs/car-loop.json] [--param NAME=VALUE ...]
       python3 bench/routes.py --params      (prints PARAMS)"""
import argparse
import copy
import json
import math
import os
import random

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE_CONFIG = os.path.join(ROOT, 'configs', 'car-loop.json')

# Every parameter of the generator; `generate(seed, params=...)` overrides any of them.
PARAMS = {
    # Length and sampling.
    'length_m': [380.0, 520.0],        # total arc length, drawn uniformly per route
    'sample_spacing_m': 0.5,           # waypoint spacing (the length is split into equal steps near it)
    'integration_substeps': 10,        # Simpson sub-steps per waypoint interval for x(s), y(s)
    'lead_in_m': [30.0, 50.0],         # the first straight (the initial error settles on it)
    'run_out_min_m': 20.0,             # the last straight is at least this long
    # Elements after the lead-in.
    'straight_probability': 0.35,      # after an arc: P(back to a straight) (else straight on to a new arc)
    'straight_m': [15.0, 60.0],        # length of an inner straight
    'steer_fraction': 0.8,             # |kappa| <= tan(steer_fraction * limits.steer_rad) / wheelbase_m
    'arc_kappa_min_fraction': 0.1,     # |kappa| of an arc drawn in [this, 1] * kappa_max (then capped by the turn)
    'arc_turn_deg': [20.0, 110.0],     # heading change of a curve (clothoid in, arc, clothoid out), drawn;
                                       # |kappa| <= sqrt(turn * sharpness), the arc turns the rest
    'arc_min_m': 5.0,                  # shortest arc
    'same_sign_probability': 0.3,      # an arc after an arc: P(same turning direction)
    'max_heading_drift_deg': 120.0,    # an arc that would turn the route further than this from its
                                       # start heading (with its way back to kappa = 0) turns the other way
    # Clothoids: sharpness |dkappa/ds| drawn in [lo, hi] * sharpness_max, where sharpness_max keeps
    # the reference's steering rate l v |dkappa/ds| / (1 + (l kappa)^2) <= rate_fraction * limits.steer_rate_radps
    # at the cruise speed (the speed never exceeds it).
    'rate_fraction': 0.5,
    'sharpness_fraction': [0.3, 1.0],
    # Speed profile.
    'cruise_mps': [8.0, 14.0],         # drawn per route, capped by limits.speed_mps[1] - speed_margin_mps
    'speed_margin_mps': 1.0,
    'a_lat_max_mps2': 3.0,             # v <= sqrt(a_lat_max / |kappa|)
    'accel_max_mps2': 1.5,             # |v dv/ds| <= this (forward and backward pass)
    # Geometry check: parts of the route more than clearance_arc_m apart along it are at least
    # clearance_m apart in the plane (twice the simulator's 5 m stop plus a margin), so the
    # closest point of the track is never ambiguous; a route that fails is drawn again.
    'clearance_m': 12.0,
    'clearance_arc_m': 30.0,
    'clearance_spacing_m': 2.0,        # points compared, every ~this many metres
    'max_attempts': 200,
    # Placement and the initial error x(0) = e - d (simulation.initial_error, world frame).
    'start_heading_rad': [-math.pi, math.pi],
    'initial_lateral_m': [-0.3, 0.3],  # along the start normal
    'initial_longitudinal_m': [-0.1, 0.1],
    'initial_heading_rad': [-0.03, 0.03],
    'duration_margin_s': 5.0,          # simulation.duration_s = route time + this (the run stops at the end)
}


def _draw(rng, bounds):
    return rng.uniform(bounds[0], bounds[1])


def load_base(path=BASE_CONFIG):
    with open(path) as f:
        return json.load(f)


def limits_of(base, p):
    """kappa_max, sharpness at the cruise speed, the speed cap: what the base scenario allows."""
    wheelbase = base['vehicle']['wheelbase_m']
    limits = base.get('limits', {})
    kappa_max = math.tan(p['steer_fraction'] * limits.get('steer_rad', 0.6)) / wheelbase
    speed_cap = limits['speed_mps'][1] - p['speed_margin_mps'] if 'speed_mps' in limits else float('inf')
    return wheelbase, kappa_max, limits.get('steer_rate_radps'), speed_cap


def _turn(elements):
    return sum(0.5 * (k0 + k1) * length for length, k0, k1 in elements)


def _elements(rng, p, length, kappa_max, sharpness_max):
    """[(length, kappa_start, kappa_end)], total exactly `length`, starting and ending at kappa = 0."""
    sharp = lambda: _draw(rng, p['sharpness_fraction']) * sharpness_max  # noqa: E731
    out = [(_draw(rng, p['lead_in_m']), 0.0, 0.0)]
    total, kappa, heading, drift = out[0][0], 0.0, 0.0, math.radians(p['max_heading_drift_deg'])
    while True:
        if kappa != 0.0 and rng.random() < p['straight_probability']:
            plan = [(abs(kappa) / sharp(), kappa, 0.0), (_draw(rng, p['straight_m']), 0.0, 0.0)]
            new = 0.0
        else:
            sign = (1 if kappa > 0 else -1) if (kappa != 0 and rng.random() < p['same_sign_probability']) \
                else (rng.choice((-1, 1)) if kappa == 0 else (-1 if kappa > 0 else 1))
            # The curve's turn (two clothoids of sharpness c turn kappa^2 / c): kappa within reach of it.
            turn, c = math.radians(_draw(rng, p['arc_turn_deg'])), sharp()
            size = min(kappa_max * _draw(rng, [p['arc_kappa_min_fraction'], 1.0]), math.sqrt(turn * c))
            arc = max(p['arc_min_m'], (turn - size * size / c) / size)
            plan = [(abs(sign * size - kappa) / c, kappa, sign * size), (arc, sign * size, sign * size)]
            if abs(heading + _turn(plan) + 0.5 * sign * size * size / sharpness_max) > drift:
                sign = -sign  # the other way: the route keeps its general direction
                plan = [(abs(sign * size - kappa) / c, kappa, sign * size), (arc, sign * size, sign * size)]
            new = sign * size
        closing = abs(new) / sharpness_max  # the quickest way back to a straight
        if total + sum(e[0] for e in plan) + closing + p['run_out_min_m'] > length:
            break
        out += plan
        total += sum(e[0] for e in plan)
        heading += _turn(plan)
        kappa = new
    if kappa != 0.0:
        out.append((abs(kappa) / sharpness_max, kappa, 0.0))
        total += out[-1][0]
    out.append((length - total, 0.0, 0.0))
    return out


def _heading(elements, theta0):
    """theta(s) and kappa(s) of the element list (theta exact: quadratic on a clothoid)."""
    starts, thetas, s, th = [], [], 0.0, theta0
    for length, k0, k1 in elements:
        starts.append(s)
        thetas.append(th)
        s += length
        th += 0.5 * (k0 + k1) * length
    index = [0]

    def at(s_query):
        i = index[0]
        while i + 1 < len(starts) and s_query >= starts[i + 1]:
            i += 1
        while i > 0 and s_query < starts[i]:
            i -= 1
        index[0] = i
        length, k0, k1 = elements[i]
        t = min(max(s_query - starts[i], 0.0), length)
        slope = (k1 - k0) / length if length > 0 else 0.0
        return thetas[i] + k0 * t + 0.5 * slope * t * t, k0 + slope * t
    return at


def _speeds(kappas, ds, cruise, p):
    v = [min(cruise, math.sqrt(p['a_lat_max_mps2'] / abs(k)) if k != 0 else cruise) for k in kappas]
    a2 = 2 * p['accel_max_mps2'] * ds
    for i in range(1, len(v)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + a2))
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + a2))
    return v


def _clear(points, ds, p):
    step = max(1, int(round(p['clearance_spacing_m'] / ds)))
    sub = points[::step]
    gap = int(math.ceil(p['clearance_arc_m'] / (step * ds)))
    c2 = p['clearance_m'] ** 2
    for i in range(len(sub)):
        xi, yi = sub[i]
        for j in range(i + gap, len(sub)):
            if (sub[j][0] - xi) ** 2 + (sub[j][1] - yi) ** 2 < c2:
                return False
    return True


def generate(seed, params=None, base=None):
    """One route: a dict with the waypoints [(x, y, v)], the elements, what was drawn and the
    derived limits. Deterministic in (seed, params, base)."""
    p = dict(PARAMS, **(params or {}))
    base = base or load_base()
    wheelbase, kappa_max, rate_limit, speed_cap = limits_of(base, p)
    rng = random.Random(seed)
    for attempt in range(1, p['max_attempts'] + 1):
        length = _draw(rng, p['length_m'])
        cruise = min(_draw(rng, p['cruise_mps']), speed_cap)
        sharpness_max = (p['rate_fraction'] * rate_limit / (wheelbase * cruise)) if rate_limit else 1.0
        elements = _elements(rng, p, length, kappa_max, sharpness_max)
        theta0 = _draw(rng, p['start_heading_rad'])
        at = _heading(elements, theta0)
        n = max(4, int(round(length / p['sample_spacing_m'])))
        ds = length / n
        h = ds / p['integration_substeps']
        x, y, points, kappas = 0.0, 0.0, [(0.0, 0.0)], [at(0.0)[1]]
        for k in range(n):
            for m in range(p['integration_substeps']):
                s0 = k * ds + m * h
                c = [at(s0)[0], at(s0 + 0.5 * h)[0], at(s0 + h)[0]]
                x += h / 6 * (math.cos(c[0]) + 4 * math.cos(c[1]) + math.cos(c[2]))
                y += h / 6 * (math.sin(c[0]) + 4 * math.sin(c[1]) + math.sin(c[2]))
            points.append((x, y))
            kappas.append(at((k + 1) * ds)[1])
        if _clear(points, ds, p):
            break
    else:
        raise RuntimeError('routes: seed %d: no route with the clearance in %d attempts' % (seed, p['max_attempts']))
    speeds = _speeds(kappas, ds, cruise, p)
    time_s = sum(0.5 * ds * (1 / speeds[i] + 1 / speeds[i + 1]) for i in range(n))
    initial = (_draw(rng, p['initial_longitudinal_m']), _draw(rng, p['initial_lateral_m']),
               _draw(rng, p['initial_heading_rad']))
    c, s = math.cos(theta0), math.sin(theta0)
    initial_error = [initial[0] * c - initial[1] * s, initial[0] * s + initial[1] * c, initial[2]]
    return {
        'seed': seed, 'attempts': attempt, 'length_m': length, 'cruise_mps': cruise, 'kappa_max': kappa_max,
        'sharpness_max': sharpness_max, 'elements': elements, 'waypoints': [(px, py, v) for (px, py), v in zip(points, speeds)],
        'max_abs_kappa': max(abs(k) for k in kappas), 'speed_range_mps': [min(speeds), max(speeds)],
        'time_s': time_s, 'initial_error': initial_error,
        'duration_s': math.ceil(time_s + p['duration_margin_s']), 'params': p,
    }


def scenario(route, base, csv_file):
    """The base scenario with the route as its open path, its duration and initial error."""
    s = copy.deepcopy(base)
    s['name'] = 'route-%d' % route['seed']
    s['reference'] = {'kind': 'path', 'file': csv_file, 'closed': False}
    s['simulation']['duration_s'] = route['duration_s']
    s['simulation']['initial_error'] = [round(e, 6) for e in route['initial_error']]
    s['simulation']['seed'] = route['seed']
    return s


def write(route, out_dir, base):
    """Writes out_dir/route-SEED.csv and out_dir/route-SEED.json (its reference names the CSV
    beside it); returns the scenario's path."""
    os.makedirs(out_dir, exist_ok=True)
    name = 'route-%d' % route['seed']
    with open(os.path.join(out_dir, name + '.csv'), 'w', encoding='ascii', newline='\n') as f:
        f.write('x_m,y_m,speed_mps\n')
        # 6 decimals, not car-loop's 3: at 0.5 m spacing a 0.5 mm rounding would put ~0.008 1/m of
        # noise into the spline's curvature.
        for x, y, v in route['waypoints']:
            f.write('%.6f,%.6f,%.3f\n' % (x, y, v))
    path = os.path.join(out_dir, name + '.json')
    with open(path, 'w') as f:
        json.dump(scenario(route, base, name + '.csv'), f, indent=1)
        f.write('\n')
    return path


def describe(route):
    turns = sum(1 for _, k0, k1 in route['elements'] if k0 == k1 and k0 != 0)
    return ('route %d: %.1f m, %d elements (%d arcs), max |kappa| %.4f 1/m (limit %.4f), speed %.2f-%.2f m/s '
            '(cruise %.2f), %.1f s, initial error [%+.3f, %+.3f, %+.4f], %d attempt(s)' % (
                route['seed'], route['length_m'], len(route['elements']), turns, route['max_abs_kappa'],
                route['kappa_max'], route['speed_range_mps'][0], route['speed_range_mps'][1], route['cruise_mps'],
                route['time_s'], *route['initial_error'], route['attempts']))


def parse_params(items):
    """['a_lat_max_mps2=4', 'cruise_mps=[10,12]'] -> {...} (values as JSON), names checked."""
    out = {}
    for item in items or ():
        name, _, value = item.partition('=')
        if name not in PARAMS:
            raise SystemExit('routes: unknown parameter %r (python3 bench/routes.py --params lists them)' % name)
        out[name] = json.loads(value)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('seed', type=int, nargs='?')
    ap.add_argument('--out', default='.', help='output folder (default: .)')
    ap.add_argument('--config', default=BASE_CONFIG, help='base scenario (default: configs/car-loop.json)')
    ap.add_argument('--param', action='append', help='NAME=VALUE (JSON), overrides PARAMS (repeatable)')
    ap.add_argument('--params', action='store_true', help='print the parameters and exit')
    a = ap.parse_args()
    params = parse_params(a.param)
    if a.params or a.seed is None:
        print(json.dumps(dict(PARAMS, **params), indent=1))
        return
    base = load_base(a.config)
    route = generate(a.seed, params, base)
    print('%s -> %s' % (describe(route), write(route, a.out, base)))


if __name__ == '__main__':
    main()
