"""Shared helpers of bench/tracking and bench/tune (docs/benchmark.md): scenario variants written
beside the run's output, their tables (almmpc grid, once per variant), closed-loop runs
(almmpc simulate --no-plot) and their summaries."""
import copy
import json
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ALMMPC = os.environ.get('BENCH_ALMMPC', os.path.join(ROOT, 'build', 'bin', 'almmpc'))  # the test sets it
CONFIGS = ('car-circle', 'car-double-lane-change', 'car-loop')
PLANTS = ('kinematic', 'dynamic')
CONTROLLERS = ('mpc', 'pure-pursuit', 'stanley', 'lqr')
# The mpc's vehicle.slip_compensation on each plant: the car's own (docs/tracking.md "Slip"). The
# kinematic car has no slip; the dynamic plant's tyres are the scenario's vehicle data, which the
# feedforward reads. BENCH_SLIP=none runs the mpc without it on both (the paper's model);
# BENCH_SLIP and BENCH_SLIP_KINEMATIC set the dynamic and the kinematic plant's (e.g. observer, what
# the car configurations ship).
SLIP_COMPENSATION = {'kinematic': os.environ.get('BENCH_SLIP_KINEMATIC', 'none'),
                     'dynamic': os.environ.get('BENCH_SLIP', 'feedforward')}
# BENCH_OBSERVER_MODEL=constant|lateral-acceleration: the slip observer's disturbance model
# (simulate --observer-model, vehicle.observer_model) where the mpc runs the observer.
OBSERVER_MODEL = os.environ.get('BENCH_OBSERVER_MODEL')
# The car's actuator (docs/tracking.md "Delay and lag"): BENCH_ACTUATOR="DELAY,TAU" gives every run's
# plant an input delay and a steering lag, which the mpc knows (simulate --actuator); with
# BENCH_PLANT_ACTUATOR="DELAY,TAU" the plant has those instead (a mismatch). The peers get the same
# plant; they have no model to compensate with.
ACTUATOR = os.environ.get('BENCH_ACTUATOR')
PLANT_ACTUATOR = os.environ.get('BENCH_PLANT_ACTUATOR')
# BENCH_DELAY_RANGE="LOW,HIGH": the range the mpc is told the delay lies in (simulate --delay-range,
# vehicle.input_delay_range_s); it identifies the delay within it (by default within [0.5, 1.5] x the
# told delay). "none": the told delay alone, not identified.
DELAY_RANGE = os.environ.get('BENCH_DELAY_RANGE')


def _check_delay_range():
    """A stated range must hold the delay the mpc is told (BENCH_ACTUATOR's; the configurations have none)."""
    if not DELAY_RANGE or DELAY_RANGE == 'none':
        return
    try:
        low, high = (float(x) for x in DELAY_RANGE.split(','))
        told = float(ACTUATOR.split(',')[0]) if ACTUATOR else 0.0
    except ValueError:
        sys.exit('bench: BENCH_DELAY_RANGE="%s" is not LOW,HIGH or none%s' % (
            DELAY_RANGE, '' if not ACTUATOR else ' (or BENCH_ACTUATOR="%s" is not DELAY,TAU)' % ACTUATOR))
    if not low <= told <= high:
        sys.exit('bench: BENCH_DELAY_RANGE=%s must hold the delay the mpc is told, %g s (BENCH_ACTUATOR=DELAY,TAU; '
                 'without it the configurations have none)' % (DELAY_RANGE, told))


_check_delay_range()
# The mpc's dropout.rule (docs/tracking.md "Dropout rules"): BENCH_DROPOUT_RULE=zero|predict|plan
# overrides the scenario's.
DROPOUT_RULE = os.environ.get('BENCH_DROPOUT_RULE')
# BENCH_REFERENCE_INDEX=time|arc: the loop's reference index (simulate --reference-index; every
# controller's, since the index is the closed loop's), in place of the scenario's.
REFERENCE_INDEX = os.environ.get('BENCH_REFERENCE_INDEX')
# BENCH_HORIZON=p and BENCH_PREVIEW=on|off: the mpc's horizon and preview (simulate --horizon,
# --preview; docs/tracking.md "Preview"), in place of the scenario's.
HORIZON = os.environ.get('BENCH_HORIZON')
PREVIEW = os.environ.get('BENCH_PREVIEW')
# BENCH_PREDICTION_STEP=m: with preview, the mpc's prediction step in samples (simulate --prediction-step).
PREDICTION_STEP = os.environ.get('BENCH_PREDICTION_STEP')
# BENCH_UNCERTAINTY=sequence|first: the mpc's quantizer.uncertainty (simulate --quantizer-uncertainty).
UNCERTAINTY = os.environ.get('BENCH_UNCERTAINTY')
# BENCH_CHANNEL: the channel's success probability of the runs that do not set their own (the
# routes; the tables keep the scenario's design value).
CHANNEL = os.environ.get('BENCH_CHANNEL')


def check_build():
    if not os.access(ALMMPC, os.X_OK):
        sys.exit('bench: build %s first (cmake --build build --target almmpc)' % ALMMPC)


def load_scenario(path):
    """A scenario file as a dict, its reference file made absolute (the copies live elsewhere)."""
    with open(path) as f:
        s = json.load(f)
    ref = s['reference']
    if 'file' in ref and not os.path.isabs(ref['file']):
        ref['file'] = os.path.join(os.path.dirname(os.path.abspath(path)), ref['file'])
    return s


def load_config(name):
    return load_scenario(os.path.join(ROOT, 'configs', name + '.json'))


def variant(name, out, tag, success_probability=None, error_bound=None, q1_position_scale=1.0, q2_scale=1.0,
            steer_rate_limit=True, base=None):
    """Writes a copy of configs/<name>.json (or of the scenario dict `base`, e.g. a route of
    bench/routes.py) with the design changed (γ̄, Δ_u, the MPC's weights)
    to out/<name>/<tag>/scenario.json (steer_rate_limit=False: without the steering-rate limit, for
    a diagnosis only), grids its table there once, and returns (scenario, table) or None when LMI (19) is infeasible or the table does not certify."""
    s = copy.deepcopy(base) if base is not None else load_config(name)
    if success_probability is not None:
        s['dropout']['success_probability'] = success_probability
    if error_bound is not None:
        s['quantizer']['error_bound'] = error_bound
    s['weights']['Q1'][0] *= q1_position_scale
    s['weights']['Q1'][1] *= q1_position_scale
    s['weights']['Q2'] = [q2_scale * w for w in s['weights']['Q2']]
    if not steer_rate_limit:
        s['limits'].pop('steer_rate_radps', None)
    d = os.path.join(out, name, tag)
    os.makedirs(d, exist_ok=True)
    scenario, table = os.path.join(d, 'scenario.json'), os.path.join(d, 'table.json')
    text = json.dumps(s, indent=1)
    old = open(scenario).read() if os.path.exists(scenario) else None
    if old != text or not os.path.exists(table):
        with open(scenario, 'w') as f:
            f.write(text)
        if os.path.exists(table):
            os.remove(table)
        with open(os.path.join(d, 'grid.json'), 'w') as log, open(os.path.join(d, 'grid.err'), 'w') as err:
            rc = subprocess.call([ALMMPC, 'grid', '--config', scenario, '--out', table, '--threads', '2'],
                                 stdout=log, stderr=err)
        if rc != 0:
            if os.path.exists(table):
                os.remove(table)
            return None
    return scenario, table


def grid_error(out, name, tag):
    """Why `variant` made no table: the last line almmpc grid wrote to stderr (a scenario it refused,
    LMI (19) infeasible, a table that did not certify), or that it wrote none."""
    path = os.path.join(out, name, tag, 'grid.err')
    lines = open(path).read().strip().splitlines() if os.path.exists(path) else []
    return lines[-1] if lines else 'LMI (19) infeasible or the table did not certify (no message)'


def simulate(scenario, table, run_dir, controller, plant, seed, gains=(), channel=None, solver=None,
             actuator=None, plant_actuator=None, dropout_rule=None, scalar=None, quiet=False, delay_range=None):
    """One closed loop; returns its summary.json (as a dict). actuator and plant_actuator ("DELAY,TAU")
    and dropout_rule (the mpc's), when given, replace BENCH_ACTUATOR, BENCH_PLANT_ACTUATOR and
    BENCH_DROPOUT_RULE; scalar (the mpc's, "double" or "float") is simulate --scalar. quiet: without
    simulate's line on stderr for a failed run (the caller reports the summary's end). delay_range
    ("LOW,HIGH", the mpc's), when given, replaces BENCH_DELAY_RANGE."""
    actuator = ACTUATOR if actuator is None else actuator
    plant_actuator = PLANT_ACTUATOR if plant_actuator is None else plant_actuator
    dropout_rule = DROPOUT_RULE if dropout_rule is None else dropout_rule
    delay_range = DELAY_RANGE if delay_range is None else delay_range
    args = [ALMMPC, 'simulate', '--config', scenario, '--table', table, '--plant', plant, '--controller', controller,
            '--seed', str(seed), '--out-dir', run_dir, '--no-plot', '--allow-failure']
    for g in gains:
        args += ['--gain', g]
    if channel is None and CHANNEL:
        channel = float(CHANNEL)
    if channel is not None:
        args += ['--success-probability', repr(channel)]
    if solver is not None:
        args += ['--solver', solver]
    if controller == 'mpc' and plant in SLIP_COMPENSATION:
        args += ['--slip-compensation', SLIP_COMPENSATION[plant]]
    if controller == 'mpc' and OBSERVER_MODEL:
        args += ['--observer-model', OBSERVER_MODEL]
    if controller == 'mpc' and dropout_rule:
        args += ['--dropout-rule', dropout_rule]
    if controller == 'mpc' and scalar:
        args += ['--scalar', scalar]
    if controller == 'mpc' and HORIZON:
        args += ['--horizon', HORIZON]
    if controller == 'mpc' and PREVIEW:
        args += ['--preview', PREVIEW]
    if controller == 'mpc' and PREDICTION_STEP:
        args += ['--prediction-step', PREDICTION_STEP]
    if controller == 'mpc' and UNCERTAINTY:
        args += ['--quantizer-uncertainty', UNCERTAINTY]
    if REFERENCE_INDEX:
        args += ['--reference-index', REFERENCE_INDEX]
    if actuator:
        args += ['--actuator', actuator]
    if plant_actuator:
        args += ['--plant-actuator', plant_actuator]
    if controller == 'mpc' and delay_range:
        args += ['--delay-range', delay_range]
    subprocess.check_call(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL if quiet else None)
    with open(os.path.join(run_dir, 'summary.json')) as f:
        return json.load(f)


def gain_args(gains):
    """{"stanley.gain_per_s": 2} -> ["stanley.gain_per_s=2"]"""
    return tuple('%s=%r' % (k, v) for k, v in sorted(gains.items()))


def mean_rms(runs):
    return statistics.mean(r['lateral_error_m']['rms'] for r in runs)


def completed(runs):
    return sum(1 for r in runs if r['completed'])


def violations(runs):
    """Steps whose transmitted input broke a limit, before the actuator's clamp."""
    return sum(r['command_violations'] for r in runs)


def clamps(runs):
    """Steps where the actuator's clamp changed what arrived (dropouts, synthetic error)."""
    return sum(r['actuator_clamps'] for r in runs)


def machine_line():
    with open('/proc/loadavg') as f:
        load = ' '.join(f.read().split()[:3])
    return '%d cores, load %s' % (os.cpu_count(), load)
