"""``roll-predictor analyze`` run in-process: tables, JSON, YAML vehicles, errors, figures."""

import json
import math

import numpy as np
import pytest

from roll_predictor.cli import COMMANDS, main
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.model.yaw_roll import continuous_matrices, steady_state
from roll_predictor.plots import PAPER_FIGURES

SPEED = 33.333


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_table_output_has_labels(capsys):
    code, out, err = run(capsys, 'analyze')
    assert code == 0 and err == ''
    for label in ('A (x', 'B:', 'beta', 'phi_dot', 'a_beta_phi_dot', 'a_phi_r', 'yaw-rate gain',
                  'side-slip gain', 'roll gradient', 'deg per m/s^2', 'understeer gradient',
                  'eigenvalues', 'wn [rad/s]', 'zeta', 'preset paper_loaded'):
        assert label in out, label
    lines = out.splitlines()
    table = lines.index('A (x\' = A x + B delta):')
    assert lines[table + 1].split() == ['beta', 'r', 'phi_dot', 'phi']  # column labels
    assert [line.split()[0] for line in lines[table + 2:table + 6]] == ['beta', 'r', 'phi_dot',
                                                                        'phi']  # row labels
    assert f"{math.degrees(steady_state(PRESETS['paper_loaded'], SPEED).roll_gradient):.4g}" in out


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_json_output(capsys, name):
    code, out, _ = run(capsys, 'analyze', '--preset', name, '--json', '--speed', '25')
    assert code == 0
    report = json.loads(out)
    for key in ('A', 'B', 'coupling', 'steady_state', 'eigenvalues', 'vehicle', 'speed'):
        assert key in report, key
    a, b = continuous_matrices(PRESETS[name], 25.0)
    assert np.array(report['A']).shape == (4, 4)
    np.testing.assert_allclose(report['A'], a, rtol=1e-15)
    np.testing.assert_allclose(report['B'], b, rtol=1e-15)
    assert report['speed'] == 25.0 and report['vehicle'] == PRESETS[name].to_dict()
    ev = np.sort_complex(np.linalg.eigvals(a))
    got = np.sort_complex([complex(e['real'], e['imag']) for e in report['eigenvalues']])
    np.testing.assert_allclose(got, ev, rtol=1e-12)
    first = report['eigenvalues'][0]
    assert first['damping_ratio'] == pytest.approx(-first['real'] / abs(complex(
        first['real'], first['imag'])))
    assert report['steady_state']['roll_gradient_deg'] == pytest.approx(
        math.degrees(report['steady_state']['roll_gradient']))


def test_vehicle_yaml(capsys, tmp_path):
    path = tmp_path / 'truck.yaml'
    path.write_text('/**:\n  ros__parameters:\n    vehicle_preset: paper_unloaded\n'
                    '    vehicle:\n      roll_moment_arm: 0.6\n', encoding='utf-8')
    code, out, _ = run(capsys, 'analyze', '--vehicle', str(path), '--json')
    assert code == 0
    report = json.loads(out)
    expected = PRESETS['paper_unloaded'].with_values(roll_moment_arm=0.6)
    assert report['vehicle'] == expected.to_dict()
    np.testing.assert_allclose(report['A'], continuous_matrices(expected, SPEED)[0])


@pytest.mark.parametrize('argv, words', [
    (['--preset', 'bus'], ["'bus' is unknown", 'paper_loaded']),
    (['--speed', '0'], ['speed', 'finite speed > 0']),
    (['--speed', 'nan'], ['speed', 'finite speed > 0']),
    (['--vehicle', '/nonexistent/truck.yaml'], ['No such file', 'truck.yaml']),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, words):
    code, out, err = run(capsys, 'analyze', *argv)
    assert code == 2 and out == ''
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err
    assert err.startswith('roll-predictor analyze: error:')
    for word in words:
        assert word in err


@pytest.mark.parametrize('text, words', [
    ('/**:\n  ros__parameters:\n    vehicle:\n      mass: -3\n', ['vehicle.mass', 'range']),
    ('/**:\n  ros__parameters:\n    vehicle:\n      roll_stiffness: 1000\n',
     ['vehicle.roll_stiffness', 'must exceed']),
    ('/**:\n  ros__parameters:\n    vehicle:\n      wheels: 6\n', ['unknown', 'wheels']),
    ('/**: [unclosed\n', ['while parsing']),
    ('just text\n', ['not a ROS params YAML']),
    ('/**:\n  ros__parameters:\n    vehicle: 3\n', []),
])
def test_bad_yaml_exits_2(capsys, tmp_path, text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(text, encoding='utf-8')
    code, _, err = run(capsys, 'analyze', '--vehicle', str(path))
    assert code == 2 and len(err.strip().splitlines()) == 1
    for word in words:
        assert word in err


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    assert main(['analyze', '--preset', 'paper_loaded', '--vehicle', 'x.yaml']) == 2
    assert main(['analyze', '--speed', 'fast']) == 2
    capsys.readouterr()


def test_help_exits_0(capsys):
    assert main(['--help']) == 0
    assert 'analyze' in capsys.readouterr().out


def test_commands_are_registrations():
    names = [c.name for c in COMMANDS]
    assert names[0] == 'analyze' and len(set(names)) == len(names)
    assert {'simulate', 'replay', 'evaluate', 'identify'} <= set(names)
    assert all(callable(c.add_arguments) and callable(c.run) for c in COMMANDS)


def test_plot_writes_the_paper_figures(capsys, tmp_path):
    out_dir = tmp_path / 'figs'
    code, out, _ = run(capsys, 'analyze', '--preset', 'paper_unloaded', '--plot', str(out_dir))
    assert code == 0
    for name in PAPER_FIGURES:
        png = out_dir / name
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
        assert png.stat().st_size > 10_000
        assert f'wrote {png}' in out
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(PAPER_FIGURES)
