"""``make study``: regenerate every committed study result from one clean commit.

::

    make study [STUDY_ARGS='--stages study_s2018 sensitivity --workers 2']
    python -m push_experiment.make_study [--stages S ...] [--workers W] [--list]
                                         [--dry-run] [--resume] [--from-committed-heaps]

Refuses to start on a checkout with local changes (``git status --porcelain`` not empty:
a modified, staged or untracked file), naming them, because the results would not come
from the commit they record. Then runs the stages of :data:`STAGES` in order (or those
of ``--stages``, in :data:`STAGES` order): each removes its output folders (keeping
their hand-written :data:`KEPT_FILES`), runs its
commands from the repository root and checks that every results folder it wrote has a
``config.json`` whose ``source`` is ``{'commit': <HEAD>, 'dirty': false}`` (folders
whose tool records no source get one written here, with the commands). Before every
stage it checks that HEAD and the source (everything outside ``docs/results``) are still
those of the start. ``docs/results/make_study.json`` records the commit, per stage the
commands, outputs, seconds and status; the loose result files (``compare_*.json``,
``clearing_*.json``) are covered by it.

``--resume`` continues an interrupted run: changes under ``docs/results`` are allowed,
stages the record marks done at the same commit are skipped, a stage it marks started
(or failed) keeps its outputs and the studies and the held-out lookahead reuse their
finished per-heap files (``--resume`` of the studies and of the :data:`RESUMABLE`
modules), and a stage not started at that commit runs as in a fresh run (its old
outputs removed first, so no stale file survives). Each process saves only its own
stages' entries into the record as it finds it on disk, so a second ``--resume``
process running other stages beside the first does not erase them. ``--from-committed-heaps``
runs the push_experiment stages on their committed ``heaps.jsonl.gz`` (``--heaps-file``:
no Algorithm 1; the heaps are those of the commit).
"""

import argparse
from dataclasses import dataclass, field
import datetime
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

RESULTS = 'docs/results'
RECORD = f'{RESULTS}/make_study.json'
PY = 'python'
OURS = ('quasi_random', 'boundary_shear', 'free_space', 'max_clearance', 'cluster_diffusion')
PAPER_LITERAL = tuple(f'{p}_paper' for p in OURS)
MAIN_POLICIES = OURS + ('finger_clearance',) + PAPER_LITERAL
# Hand-written files inside results folders (a result's README, a pre-registration):
# documentation of a result, not its output, so a stage replacing the folder keeps them.
KEPT_FILES = ('README.md', 'PLAN.md')
# Modules besides the studies (push_experiment.cli) whose command line continues an
# interrupted run with ``--resume``.
RESUMABLE = ('push_experiment.lookahead_heldout',)
NOISE_SETTINGS = (('base', 1, 32), ('fuse3', 3, 32), ('s128', 1, 128), ('fuse3_s128', 3, 128))


@dataclass
class Stage:
    """One step of ``make study``.

    Attributes
    ----------
    name : str
    outputs : tuple of str
        Results folders or files (repository-relative) the stage rewrites; every
        command's ``--out`` not inside one of them is added.
    commands : list of list of str
        Command lines, run in order from the repository root; ``{workers}`` is replaced.
    studies : tuple of str
        The push_experiment folders among the outputs (``--resume`` and
        ``--from-committed-heaps`` apply to them).
    post : str
        Name of a function of this module run after the commands ('' for none).
    note : str
    stamp : tuple of str
        Output folders whose tool records no source: :func:`write_stamp` writes their
        ``config.json``.
    """

    name: str
    outputs: tuple
    commands: list
    studies: tuple = ()
    post: str = ''
    note: str = ''
    stamp: tuple = field(default_factory=tuple)

    def __post_init__(self) -> None:
        outputs = list(self.outputs)
        for command in self.commands:
            out = command[command.index('--out') + 1]
            if not any(out == o or out.startswith(o + '/') for o in outputs):
                outputs.append(out)
        self.outputs = tuple(outputs)


def _study(out: str, heaps: int, seed: int, *extra: str) -> list:
    return [PY, '-m', 'push_experiment.cli', '--heaps', str(heaps), '--seed', str(seed),
            '--workers', '{workers}', '--no-progress', *extra, '--out', out]


def _compare(policy: str, reference: str, studies: list, name: str, *extra: str) -> list:
    return [PY, '-m', 'push_experiment.compare', '--studies', *studies, '--policy', policy,
            '--reference', reference, *extra, '--out', f'{RESULTS}/{name}']


def _heldout_and_report(out: str, first: int, heaps: int, *extra: str) -> list:
    """grasp_calibration's held-out run on observed input (heaps first..first+heaps-1 of
    seed 2026, ``extra`` its further options) and its report, into ``out``."""
    csv = f'{out}/heldout_grasps_{first}_{first + heaps - 1}.csv'
    return [[PY, '-m', 'push_experiment.grasp_calibration', 'heldout', '--heaps', str(heaps),
             '--first', str(first), '--workers', '{workers}', '--sources', 'observed',
             *extra, '--out', out],
            [PY, '-m', 'push_experiment.grasp_calibration', 'report', '--csv', csv, '--out',
             out]]


def _refit_and_heldout(out: str, first: int, heaps: int, heldout_first: int,
                       earlier: tuple = (), features: bool = False) -> list:
    """A calibration maps' refit and its held-out run (issue 24, observed input, seed
    2026): grasp_calibration's fit on heaps first..first+heaps-1 into ``out``, the maps
    calibrated on ``earlier`` fit CSVs and that fit's, then :func:`_heldout_and_report`
    on 300 heaps from ``heldout_first``."""
    tag = f'_{first}_{first + heaps - 1}'
    fit = [PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', str(heaps),
           '--first', str(first), '--workers', '{workers}', '--sources', 'observed',
           '--no-grid', *(['--features'] if features else []), '--tag', tag, '--out', out]
    return [fit,
            [PY, '-m', 'push_experiment.grasp_calibration', 'calibrate', '--csv', *earlier,
             f'{out}/fit_grasps{tag}.csv', '--out', out],
            *_heldout_and_report(out, heldout_first, 300)]


S2018 = f'{RESULTS}/study_s2018'
SIM = f'{RESULTS}/study_s2018_sim_lookahead'
S31 = f'{RESULTS}/study_s31_heldout'

#: Output folder of the points model's second pass (issue 24).
POINTS2 = f'{RESULTS}/grasp_calibration_points2'
#: The seal strain fix's held-out run and its checks (issue 24).
POINTS3 = f'{RESULTS}/grasp_calibration_points3'
SEAL = f'{RESULTS}/observed_seal_strain'
#: The jaw hold model's refit maps and pre-registered held-out run (issue 24, third pass).
POINTS4 = f'{RESULTS}/grasp_calibration_points4'
#: The same model's maps refit on more fit heaps, and their pre-registered held-out run.
POINTS5 = f'{RESULTS}/grasp_calibration_points5'
#: The maps refit for the approach-path and floor checks, and their held-out run.
POINTS6 = f'{RESULTS}/grasp_calibration_points6'
#: The same model's maps refit on twice the fit heaps, and their held-out run.
POINTS7 = f'{RESULTS}/grasp_calibration_points7'
#: The jaw hold model refit for the current geometry (not adopted).
POINTS8 = f'{RESULTS}/grasp_calibration_points8'
#: Jaw grasps planned where the open fingers would land: selection, maps, held out.
POINTS9 = f'{RESULTS}/grasp_calibration_points9'
#: Suction within the driver's 20 deg: selection, maps, held out.
POINTS10 = f'{RESULTS}/grasp_calibration_points10'
#: The 20 deg suction cone judged by what the cell picks: selection, maps, held out.
POINTS11 = f'{RESULTS}/grasp_calibration_points11'
#: Boosted trees rerank the jaws' refined candidates: fit, selection, held out.
POINTS12 = f'{RESULTS}/grasp_calibration_points12'
#: The trees judged again by pile_5 declutter, twice the rounds, both arms at one commit.
POINTS13 = f'{RESULTS}/grasp_calibration_points13'
#: What any observed candidate picks on make demo's heaps, first view (issue 24).
CEILING = f'{RESULTS}/demo_ceiling'
#: What the simulated gripper hits when an observed grasp misses, and the misses of the
#: model with the approach path and floor checks (issue 24).
MISSES = f'{RESULTS}/grasp_miss_diagnosis'
#: The cycle's memory of missed objects: its retry map fitted, then held out (issue 24).
RETRY = f'{RESULTS}/retry_memory'
#: What a wider suction approach cone would take from pile_5 start states (issues 24, 26).
TILT = f'{RESULTS}/tilt_cone'


def _retry_run(seed: int, out: str, *extra: str) -> list:
    """retry_memory's clutter-removal run of ``seed`` (its PLAN.md)."""
    return [PY, '-m', 'push_experiment.clutter_removal', '--scene', 'pile_5', 'pile_10',
            '--rounds', '60', '--hard-heaps', '60', '--seed', str(seed), '--workers',
            '{workers}', '--modes', 'grasp_only', 'threshold:boundary_shear', *extra, '--out',
            out]


def _pile5_selection(out: str, rounds: int, seed: int, before: tuple = (),
                     after: tuple = ()) -> list:
    """A selection's runs: pile_5 grasping alone, ``rounds`` rounds of ``seed``, into
    ``out``/before and ``out``/after (each with its extra options), then their paired
    comparison, ``out``/selection.json."""
    runs = [[PY, '-m', 'push_experiment.clutter_removal', '--scene', 'pile_5', '--rounds',
             str(rounds), '--seed', str(seed), '--workers', '{workers}', '--modes',
             'grasp_only', *extra, '--out', f'{out}/{arm}']
            for arm, extra in (('before', before), ('after', after))]
    return runs + [[PY, 'scripts/compare_rounds.py', f'{out}/before', f'{out}/after',
                    '--scene', 'pile_5', '--mode', 'grasp_only', '--out',
                    f'{out}/selection.json']]


def _value_run(heaps: int, seed: int, out: str) -> list:
    """The value rule against grasping alone on ``heaps`` hard heaps of ``seed``
    (clutter_removal's push_calibration/ and push_value_heldout/)."""
    return [PY, '-m', 'push_experiment.clutter_removal', '--hard-heaps', str(heaps), '--seed',
            str(seed), '--workers', '{workers}', '--modes', 'grasp_only',
            'value:sim_lookahead', '--out', out]


STAGES = [
    Stage('study_s2018', (S2018,),
          [_study(S2018, 1000, 2018, '--policies', *MAIN_POLICIES)], studies=(S2018,),
          post='paper_subsets',
          note='the main study: our five, finger_clearance and the paper-literal five on '
               'the same 1,000 heaps; paper_five/ and paper_literal/ analyse each family '
               'alone'),
    Stage('sensitivity', (f'{RESULTS}/sensitivity',),
          [[PY, '-m', 'push_experiment.sensitivity', '--study', S2018, '--workers',
            '{workers}', '--no-progress', '--out', f'{RESULTS}/sensitivity']],
          note='study_s2018 re-scored: object translation 1, 2.5, 5, 10 mm x 32, 128 samples'),
    Stage('compare_finger_clearance', (f'{RESULTS}/compare_finger_clearance_vs_boundary_'
                                       'shear.json',),
          [_compare('finger_clearance', 'boundary_shear', [S2018],
                    'compare_finger_clearance_vs_boundary_shear.json')]),
    Stage('study_s2018_sim_lookahead', (SIM,),
          [_study(SIM, 1000, 2018, '--no-images', '--policies', 'sim_lookahead'),
           *[_compare('sim_lookahead', ref, [SIM, S2018],
                      f'compare_sim_lookahead_vs_{ref}.json')
             for ref in ('boundary_shear', 'free_space', 'max_clearance')]],
          studies=(SIM,)),
    Stage('study_s2018_lookahead', (f'{RESULTS}/study_s2018_lookahead',),
          [_study(f'{RESULTS}/study_s2018_lookahead', 150, 2018, '--no-images', '--policies',
                  'boundary_shear', 'quality_lookahead'),
           _compare('quality_lookahead', 'boundary_shear',
                    [f'{RESULTS}/study_s2018_lookahead', S2018],
                    'compare_quality_lookahead_vs_boundary_shear.json')],
          studies=(f'{RESULTS}/study_s2018_lookahead',)),
    Stage('study_s2018_cloud', (f'{RESULTS}/study_s2018_cloud',
                                f'{RESULTS}/study_s2018_cloud_sim_lookahead'),
          [_study(f'{RESULTS}/study_s2018_cloud', 60, 2018, '--input', 'cloud'),
           _study(f'{RESULTS}/study_s2018_cloud_sim_lookahead', 60, 2018, '--input', 'cloud',
                  '--no-images', '--policies', 'boundary_shear', 'sim_lookahead')],
          studies=(f'{RESULTS}/study_s2018_cloud', f'{RESULTS}/study_s2018_cloud_sim_lookahead')),
    Stage('study_s31_heldout', (S31,),
          [_study(S31, 400, 31, '--policies', 'quasi_random', 'boundary_shear',
                  'max_clearance', 'sim_lookahead'),
           *[_compare('sim_lookahead', ref, [S31], f'compare_sim_lookahead_vs_{ref}_s31.json',
                      '--improvable-policies', 'quasi_random', 'boundary_shear',
                      'max_clearance') for ref in ('boundary_shear', 'max_clearance')]],
          studies=(S31,)),
    Stage('clearing', tuple(f'{RESULTS}/clearing_s7_h8{s}.json'
                            for s in ('', '_sim_lookahead', '_sim_lookahead_f2')),
          [[PY, '-m', 'push_experiment.clearing', '--study', S2018, '--heaps', '8', '--seed',
            '7', '--policies', 'quasi_random', 'boundary_shear', 'max_clearance', '--out',
            f'{RESULTS}/clearing_s7_h8.json'],
           [PY, '-m', 'push_experiment.clearing', '--study', SIM, '--heaps', '8', '--seed',
            '7', '--policies', 'sim_lookahead', '--psi', 'predicted', '--out',
            f'{RESULTS}/clearing_s7_h8_sim_lookahead.json'],
           [PY, '-m', 'push_experiment.clearing', '--study', SIM, '--heaps', '8', '--seed',
            '7', '--policies', 'sim_lookahead', '--psi', 'predicted', '--push-factor', '2',
            '--out', f'{RESULTS}/clearing_s7_h8_sim_lookahead_f2.json']]),
    Stage('grasp_calibration', (f'{RESULTS}/grasp_calibration',),
          [[PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '90',
            '--workers', '{workers}', '--out', f'{RESULTS}/grasp_calibration'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'heldout', '--heaps', '90',
            '--first', '90', '--workers', '{workers}', '--out',
            f'{RESULTS}/grasp_calibration'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'heldout', '--heaps', '12',
            '--first', '180', '--workers', '{workers}', '--out',
            f'{RESULTS}/grasp_calibration'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'report', '--csv',
            f'{RESULTS}/grasp_calibration/heldout_grasps_90_179.csv',
            f'{RESULTS}/grasp_calibration/heldout_grasps_180_191.csv', '--out',
            f'{RESULTS}/grasp_calibration']],
          stamp=(f'{RESULTS}/grasp_calibration',)),
    # The points model of observed grasps (issue 24): its noise fit on heaps 0..23, then the
    # pre-registered held-out run on heaps 100..159 (its PLAN.md).
    Stage('grasp_calibration_points', (f'{RESULTS}/grasp_calibration_points',),
          [[PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '24',
            '--workers', '{workers}', '--sources', 'observed', '--out',
            f'{RESULTS}/grasp_calibration_points'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'heldout', '--heaps', '60',
            '--first', '100', '--workers', '{workers}', '--sources', 'observed', '--out',
            f'{RESULTS}/grasp_calibration_points'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'report', '--csv',
            f'{RESULTS}/grasp_calibration_points/heldout_grasps_100_159.csv', '--out',
            f'{RESULTS}/grasp_calibration_points']],
          stamp=(f'{RESULTS}/grasp_calibration_points',)),
    # The points model's second pass (issue 24): per-grasp diagnostics of the model before
    # it (heaps 0..89, 200..293), the calibration maps' fit (400..599), the pre-registered
    # held-out run (600..899, its PLAN.md).
    Stage('grasp_calibration_points2', (POINTS2,),
          [[PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '90',
            '--workers', '{workers}', '--sources', 'observed', '--no-grid', '--features',
            '--tag', '_diag_0_89', '--out', POINTS2],
           [PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '94',
            '--first', '200', '--workers', '{workers}', '--sources', 'observed',
            '--no-grid', '--features', '--tag', '_diag_200_293', '--out', POINTS2],
           [PY, '-m', 'push_experiment.grasp_calibration', 'features', '--csv',
            f'{POINTS2}/fit_grasps_diag_0_89.csv',
            f'{POINTS2}/fit_grasps_diag_200_293.csv', '--tag',
            '_diag', '--out', POINTS2],
           [PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '200',
            '--first', '400', '--workers', '{workers}', '--sources', 'observed',
            '--no-grid', '--features', '--tag', '_400_599', '--out', POINTS2],
           [PY, '-m', 'push_experiment.grasp_calibration', 'features', '--csv',
            f'{POINTS2}/fit_grasps_400_599.csv', '--tag',
            '_400_599', '--out', POINTS2],
           [PY, '-m', 'push_experiment.grasp_calibration', 'calibrate', '--csv',
            f'{POINTS2}/fit_grasps_400_599.csv', '--out', POINTS2],
           *_heldout_and_report(POINTS2, 600, 300),
           [PY, 'scripts/quality_noise_floor.py', '--heaps', '20', '--frames', '10',
            '--fuse', '3', '--out', f'{POINTS2}/noise_floor_fuse3_h20.json'],
           [PY, 'scripts/seal_strain_check.py', '--heaps', '30', '--first', '400', '--out',
            f'{POINTS2}/seal_check_400_429.json']],
          stamp=(POINTS2,)),
    # The seal strain fix's pre-registered held-out run (heaps 900..999, its PLAN.md).
    Stage('grasp_calibration_points3', (POINTS3,),
          [*_heldout_and_report(POINTS3, 900, 100)],
          stamp=(POINTS3,)),
    # The jaw hold model (issue 24, third pass): the calibration maps refit on fit heaps
    # 1100..1199, the pre-registered held-out run (1200..1499, its PLAN.md). The hold
    # model's own fit (jaw_hold.json, scripts/fit_jaw_hold.py) reads grasps logged by the
    # second pass's model (fit_grasps_diag_1000_1099.csv, points2's 400..599): not one
    # commit's output; a make-study run removes them, and they stay in git history.
    Stage('grasp_calibration_points4', (POINTS4,),
          _refit_and_heldout(POINTS4, 1100, 100, 1200, features=True), stamp=(POINTS4,)),
    # After grasp_calibration_points4: its fit_grasps_1100_1199.csv is half the maps' fit.
    Stage('grasp_calibration_points5', (POINTS5,),
          _refit_and_heldout(POINTS5, 1500, 300, 1800,
                             (f'{POINTS4}/fit_grasps_1100_1199.csv',)), stamp=(POINTS5,)),
    # The approach-path and floor checks (merge coll): maps refit on fit heaps
    # 2100..2399, held out on 2400..2699 (its PLAN.md).
    Stage('grasp_calibration_points6', (POINTS6,),
          _refit_and_heldout(POINTS6, 2100, 300, 2400), stamp=(POINTS6,)),
    # After grasp_calibration_points6: its fit_grasps_2100_2399.csv is half the maps' fit.
    Stage('grasp_calibration_points7', (POINTS7,),
          _refit_and_heldout(POINTS7, 2760, 300, 3060,
                             (f'{POINTS6}/fit_grasps_2100_2399.csv',)), stamp=(POINTS7,)),
    # The jaw hold model refit on fit heaps 3360..3659, logged with its inputs (its
    # PLAN.md; the refit was not adopted, so the plan's later steps never ran). At a
    # later commit the fit logs that commit's hold model: the numbers move.
    Stage('grasp_calibration_points8', (POINTS8,),
          [[PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '300',
            '--first', '3360', '--workers', '{workers}', '--sources', 'observed',
            '--no-grid', '--features', '--tag', '_3360_3659', '--out', POINTS8],
           [PY, 'scripts/fit_jaw_hold.py', '--current-csv',
            f'{POINTS8}/fit_grasps_3360_3659.csv', '--rescore-csv',
            f'{POINTS8}/fit_rescored_3360_3659.csv', '--out', f'{POINTS8}/jaw_hold.json']],
          stamp=(POINTS8,)),
    # Jaw grasps raised above where the open fingers land (its PLAN.md): the selection
    # fit on points7's fit heaps 2760..3059, the maps on it, held out on 4260..4559.
    Stage('grasp_calibration_points9', (POINTS9,),
          [(steps := _refit_and_heldout(POINTS9, 2760, 300, 4260))[0],
           [PY, 'scripts/compare_fit_rows.py', f'{POINTS7}/fit_grasps_2760_3059.csv',
            f'{POINTS9}/fit_grasps_2760_3059.csv', '--out',
            f'{POINTS9}/selection/compare.json'], *steps[1:]], stamp=(POINTS9,)),
    # The cup's cone widened to the driver's 20 deg (its PLAN.md): the selection fit on
    # points9's fit heaps 2760..3059, the maps on it, held out on 3660..3959.
    Stage('grasp_calibration_points10', (POINTS10,),
          [(steps := _refit_and_heldout(POINTS10, 2760, 300, 3660))[0],
           [PY, 'scripts/compare_fit_rows.py', f'{POINTS9}/fit_grasps_2760_3059.csv',
            f'{POINTS10}/fit_grasps_2760_3059.csv', '--out',
            f'{POINTS10}/selection/compare.json'],
           [PY, '-m', 'push_experiment.grasp_calibration', 'fit', '--heaps', '300', '--first',
            '2760', '--workers', '{workers}', '--sources', 'observed', '--no-grid',
            '--features', '--suction-cone', '20', '--tag', '_2760_3059_cone20', '--out',
            f'{POINTS10}/diagnosis'],
           [PY, 'scripts/tilt_bins.py', f'{POINTS10}/diagnosis/fit_grasps_2760_3059_cone20.csv',
            '--out', f'{POINTS10}/diagnosis/tilt_bins.json']], stamp=(POINTS10,)),
    # The 20 deg cup cone judged by pile_5 declutter (its PLAN.md): maps on points10's
    # diagnosis rows; pile_5 grasping alone, seed 30, before (the plan's commit) and
    # after; held out on 3660..3959. At one commit before and after are the same code.
    Stage('grasp_calibration_points11', (POINTS11,),
          [[PY, '-m', 'push_experiment.grasp_calibration', 'calibrate', '--csv',
            f'{POINTS10}/diagnosis/fit_grasps_2760_3059_cone20.csv', '--out', POINTS11],
           *_pile5_selection(POINTS11, 200, 30),
           *_heldout_and_report(POINTS11, 3660, 300),
           [PY, 'scripts/quality_noise_floor.py', '--heaps', '8', '--frames', '10',
            '--fuse', '3', '--out', f'{POINTS11}/noise_floor_fuse3_h8.json'],
           [PY, 'scripts/demo_ceiling.py', '--out', f'{POINTS11}/demo_ceiling.json']],
          stamp=(POINTS11,)),
    # The jaws' refined candidates reranked by boosted trees (its PLAN.md): fitted on
    # points10's diagnosis rows (the package's grasp_quality/jaw_rerank.json is this
    # copy); pile_5 grasping alone, seed 34, before (the plan's commit) and after; held
    # out on 4560..4859 with the diagnostics and the trees on (points13 adopted them: at
    # one commit before and after here are the same code, with the trees).
    Stage('grasp_calibration_points12', (POINTS12,),
          [[PY, '-m', 'grasp_quality.jaw_rerank', 'fit', '--csv',
            f'{POINTS10}/diagnosis/fit_grasps_2760_3059_cone20.csv', '--out',
            f'{POINTS12}/jaw_rerank.json', '--report', f'{POINTS12}/fit.json'],
           *_pile5_selection(POINTS12, 200, 34),
           *_heldout_and_report(POINTS12, 4560, 300, '--features', '--jaw-rerank'),
           [PY, 'scripts/rerank_heldout.py', '--heldout',
            f'{POINTS12}/heldout_grasps_4560_4859.csv', '--fit',
            f'{POINTS10}/diagnosis/fit_grasps_2760_3059_cone20.csv', '--out',
            f'{POINTS12}/heldout_compare.json']],
          stamp=(POINTS12,)),
    # The trees judged by pile_5 declutter (its PLAN.md): seed 35, 400 rounds, without and
    # with the trees at one commit (before ran without a flag while the default was off).
    Stage('grasp_calibration_points13', (POINTS13,),
          [*_pile5_selection(POINTS13, 400, 35, ('--no-jaw-rerank',), ('--jaw-rerank',)),
           [PY, 'scripts/quality_noise_floor.py', '--heaps', '8', '--frames', '10',
            '--fuse', '3', '--out', f'{POINTS13}/noise_floor_fuse3_h8.json']],
          stamp=(POINTS13,)),
    # The retry map: fitted with the map off (seed 27), then the same held-out rounds
    # (seed 28) with and without it (its PLAN.md).
    Stage('retry_memory', (RETRY,),
          [_retry_run(27, f'{RETRY}/fit', '--no-retry-map'),
           [PY, '-m', 'push_experiment.retry_calibration', 'fit', '--grasps',
            f'{RETRY}/fit/grasps.csv', '--out', f'{RETRY}/fit/calibration.json'],
           # the fitted map given explicitly: the cycle's default is the identity again
           _retry_run(28, f'{RETRY}/heldout_with', '--retry-map',
                      f'{RETRY}/fit/calibration.json'),
           _retry_run(28, f'{RETRY}/heldout_without', '--no-retry-map'),
           [PY, '-m', 'push_experiment.retry_calibration', 'compare', '--with-map',
            f'{RETRY}/heldout_with', '--without-map', f'{RETRY}/heldout_without', '--out',
            f'{RETRY}/compare.json'],
           [PY, '-m', 'push_experiment.retry_calibration', 'check', '--grasps',
            f'{RETRY}/heldout_without/grasps.csv', '--map', f'{RETRY}/fit/calibration.json',
            '--out', f'{RETRY}/heldout_check.json']],
          stamp=(RETRY,)),
    # pile_5 start states (grasp_oracle_pile5's seed): the suction cone at 10, 20, 30 deg.
    # And make demo's heaps, every candidate from the first view, at 10 and 30 deg; how
    # much of the bin the arm reaches with the tool tilted.
    Stage('tilt_cone', (TILT,),
          [[PY, 'scripts/tilt_cone_check.py', '--rounds', '60', '--seed', '2426',
            '--cones', '10', '20', '30', '--workers', '{workers}', '--out',
            f'{TILT}/summary.json'],
           [PY, 'scripts/demo_ceiling.py', '--suction-cone', '10', '--out',
            f'{TILT}/demo_ceiling_10.json'],
           [PY, 'scripts/demo_ceiling.py', '--suction-cone', '30', '--out',
            f'{TILT}/demo_ceiling_30.json'],
           [PY, 'scripts/tilt_reach.py', '--grasps', '200', '--seed', '0', '--out',
            f'{TILT}/reach.json']], stamp=(TILT,)),
    # make demo's heaps: every observed candidate executed from the first view.
    Stage('demo_ceiling', (CEILING,),
          [[PY, 'scripts/demo_ceiling.py', '--out', f'{CEILING}/summary.json']],
          stamp=(CEILING,)),
    # After grasp_calibration_points4 and _points5: their fit logs are compare.json's
    # 'before' (at this change the model before it; at a later commit the model of that
    # commit, so before equals after). The diagnosis of the model before the change
    # (rows_1500_1691.csv, diagnosis_1500_1691.json) is not one commit's output: a
    # make-study run removes it, and it stays in git history.
    Stage('grasp_miss_diagnosis', (MISSES,),
          [[PY, 'scripts/grasp_miss_diagnosis.py', '--first', '1100', '--heaps', '100',
            '--workers', '{workers}', '--out', f'{MISSES}/after_1100_1199.csv'],
           [PY, 'scripts/grasp_miss_diagnosis.py', '--first', '1500', '--heaps', '100',
            '--workers', '{workers}', '--out', f'{MISSES}/after_1500_1599.csv'],
           [PY, 'scripts/grasp_miss_diagnosis.py', '--summary',
            f'{MISSES}/after_1100_1199.csv', f'{MISSES}/after_1500_1599.csv',
            '--out', f'{MISSES}/diagnosis_after.json'],
           [PY, 'scripts/grasp_miss_diagnosis.py', '--compare',
            f'before_1100_1199={POINTS4}/fit_grasps_1100_1199.csv:1100:1199',
            f'after_1100_1199={MISSES}/after_1100_1199.csv:1100:1199',
            f'before_1500_1599={POINTS5}/fit_grasps_1500_1799.csv:1500:1599',
            f'after_1500_1599={MISSES}/after_1500_1599.csv:1500:1599',
            '--out', f'{MISSES}/compare.json'],
           [PY, 'scripts/quality_noise_floor.py', '--heaps', '50', '--frames', '10',
            '--fuse', '3', '--out', f'{MISSES}/noise_floor_fuse3_h50.json']],
          stamp=(MISSES,)),
    # The seal strain fix's checks at one commit: what rejects the candidates of demo
    # heaps 4 and 2, the seal against the sim cup's rays (fit heaps 430..459, demo heaps),
    # the noise floor. The folder's 'before' files (the model before the fix, its
    # config.json) are not one commit's output: a make-study run removes them, and they
    # stay in git history.
    Stage('observed_seal_strain', (SEAL,),
          [[PY, 'scripts/observed_rejections.py', 'scripts/demo_heaps/heap_4.json',
            'scripts/demo_heaps/heap_2.json', '--out', f'{SEAL}/rejections_after.json'],
           [PY, 'scripts/seal_strain_check.py', '--heaps', '30', '--first', '430', '--out',
            f'{SEAL}/seal_check_430_459_after.json'],
           [PY, 'scripts/seal_strain_check.py', '--heap-files',
            'scripts/demo_heaps/heap_2.json', '--out', f'{SEAL}/seal_check_demo_heap_2.json'],
           [PY, 'scripts/seal_strain_check.py', '--heap-files',
            'scripts/demo_heaps/heap_4.json', '--out', f'{SEAL}/seal_check_demo_heap_4.json'],
           [PY, 'scripts/quality_noise_floor.py', '--heaps', '8', '--frames', '10',
            '--fuse', '3', '--out', f'{SEAL}/noise_floor_fuse3_h8.json']],
          stamp=(SEAL,)),
    # Heaps 0..202 in one run (203 draws give at least 200 heaps with a scenario).
    Stage('cell_cycle', (f'{RESULTS}/cell_cycle',),
          [[PY, '-m', 'push_experiment.cell_cycle_study', '--heaps', '203', '--seed', '12',
            '--workers', '{workers}', '--modes', 'grasp_only', 'threshold:boundary_shear',
            'threshold:finger_clearance', 'threshold:sim_lookahead', 'value:sim_lookahead',
            '--out', f'{RESULTS}/cell_cycle']]),
    # Issue 26's benchmark, sized to one session (its PLAN.md); it replaces cell_cycle.
    Stage('clutter_removal', (f'{RESULTS}/clutter_removal',),
          [[PY, '-m', 'push_experiment.clutter_removal', '--scene', 'pile_5', 'packed_5',
            'pile_10', '--rounds', '100', '--hard-heaps', '200', '--seed', '26', '--workers',
            '{workers}', '--modes', 'grasp_only', 'threshold:boundary_shear',
            'threshold:max_clearance', 'value:sim_lookahead', '--out',
            f'{RESULTS}/clutter_removal'],
           # the same hard heaps again, for the value rule's push calibration (pushes.csv)
           _value_run(60, 26, f'{RESULTS}/clutter_removal/push_calibration'),
           # the value rule's map fitted on them (CycleParams' default must then be refit:
           # test_push_value_calibration checks that the two agree)
           [PY, '-m', 'push_experiment.push_value_calibration', 'fit', '--pushes',
            f'{RESULTS}/clutter_removal/push_calibration/pushes.csv', '--out',
            f'{RESULTS}/clutter_removal/push_calibration/calibration.json'],
           # the installed map held out on other heaps (push_value_heldout/PLAN.md)
           _value_run(150, 32, f'{RESULTS}/clutter_removal/push_value_heldout'),
           [PY, '-m', 'push_experiment.push_value_calibration', 'check', '--pushes',
            f'{RESULTS}/clutter_removal/push_value_heldout/pushes.csv', '--out',
            f'{RESULTS}/clutter_removal/push_value_heldout/calibration.json']]),
    # Issue 26's ceiling of grasping alone on pile_5: every candidate the observed model
    # proposes, executed from the same state (seed 2426: no other result's heaps).
    # Then whole rounds followed with hindsight, beside grasp_only on the same rounds.
    Stage('grasp_oracle_pile5', (f'{RESULTS}/grasp_oracle_pile5',),
          [[PY, '-m', 'push_experiment.grasp_oracle', '--scene', 'pile_5', '--rounds', '100',
            '--seed', '2426', '--workers', '{workers}', '--out',
            f'{RESULTS}/grasp_oracle_pile5'],
           [PY, '-m', 'push_experiment.grasp_hindsight', '--scene', 'pile_5', '--rounds',
            '60', '--seed', '2426', '--workers', '{workers}', '--out',
            f'{RESULTS}/grasp_oracle_pile5/hindsight'],
           [PY, '-m', 'push_experiment.clutter_removal', '--scene', 'pile_5', '--rounds',
            '60', '--seed', '2426', '--workers', '{workers}', '--modes', 'grasp_only',
            '--out', f'{RESULTS}/grasp_oracle_pile5/hindsight/grasp_only']]),
    # The pre-registered single run (docs/results/lookahead_heldout/PLAN.md, committed
    # before it ran): this stage is that run, or its exact regeneration.
    Stage('lookahead_heldout', (f'{RESULTS}/lookahead_heldout',),
          [[PY, '-m', 'push_experiment.lookahead_heldout', '--heaps', '400', '--seed', '4817',
            '--input', 'cloud', 'state', '--workers', '{workers}', '--out',
            f'{RESULTS}/lookahead_heldout']]),
    Stage('quality_noise', (f'{RESULTS}/quality_noise',),
          [[PY, 'scripts/quality_noise_floor.py', '--heaps', '50', '--frames', '10', '--fuse',
            str(fuse), '--samples', str(samples), '--out',
            f'{RESULTS}/quality_noise/{name}.json'] for name, fuse, samples in NOISE_SETTINGS],
          post='quality_noise_summary', stamp=(f'{RESULTS}/quality_noise',)),
    # Euclidean clusters against the edge-aware method on the same rendered scenes.
    Stage('segmentation', (f'{RESULTS}/segmentation',),
          [[PY, '-m', 'push_experiment.segmentation_benchmark', '--scenes', '20', '--seed',
            '2500', '--out', f'{RESULTS}/segmentation']]),
]


def stage_names() -> list:
    """Names of every stage, in order."""
    return [s.name for s in STAGES]


def git(root: str, *args: str) -> str:
    """Output of ``git args`` in ``root`` (raises CalledProcessError on failure)."""
    return subprocess.run(['git', *args], cwd=root, capture_output=True, text=True,
                          check=True).stdout


def local_changes(root: str, allow_results: bool = False) -> list:
    """Lines of ``git status --porcelain`` (untracked files included, ignored ones not);
    with ``allow_results``, changes under ``docs/results`` are not counted."""
    spec = ['--', ':(top)', f':(exclude,top){RESULTS}'] if allow_results else []
    return [line for line in git(root, 'status', '--porcelain', *spec).splitlines() if line]


def check_clean(root: str, allow_results: bool = False) -> str:
    """HEAD of a checkout without local changes.

    Raises
    ------
    RuntimeError
        Naming the changed files: results made from them would not be the commit's.
    """
    changes = local_changes(root, allow_results)
    if changes:
        shown = '\n  '.join(changes[:20]) + ('\n  ...' if len(changes) > 20 else '')
        raise RuntimeError(
            'refusing to run: the checkout has local changes, so the results would not '
            'come from the commit they record (config.json: commit, dirty: false). Commit '
            f'or stash them first (git status --porcelain):\n  {shown}')
    return git(root, 'rev-parse', 'HEAD').strip()


def expand(command: list, workers: int) -> list:
    """``command`` with ``{workers}`` replaced and ``python`` as this interpreter."""
    return [sys.executable if c == PY else c.replace('{workers}', str(workers))
            for c in command]


def paper_subsets(root: str) -> None:
    """study_s2018's paper_five/ and paper_literal/: each family of five analysed alone."""
    import pandas as pd
    from push_experiment import report
    from push_experiment.states import HEAPS_FILE, read_heaps_file
    folder = os.path.join(root, S2018)
    df = pd.read_csv(os.path.join(folder, 'rollouts.csv'))
    _, lines = read_heaps_file(os.path.join(folder, HEAPS_FILE))
    noise = {h: line['noise_floor'] for h, line in lines.items()
             if line.get('ok') and len(line.get('noise_floor') or []) >= 2}
    for sub, policies, baseline in (('paper_five', OURS, 'quasi_random'),
                                    ('paper_literal', PAPER_LITERAL, 'quasi_random_paper')):
        report.write_analysis(df[df['policy'].isin(policies)], os.path.join(folder, sub),
                              baseline=baseline, noise_floor=noise)


def quality_noise_summary(root: str) -> None:
    """docs/results/quality_noise/summary.json from the four settings' files."""
    folder = os.path.join(root, RESULTS, 'quality_noise')
    settings = []
    for name, fuse, samples in NOISE_SETTINGS:
        with open(os.path.join(folder, f'{name}.json')) as f:
            data = json.load(f)
        settings.append({'name': name, 'flags': f'--fuse {fuse} --samples {samples}',
                         'fuse': fuse, 'num_samples': samples,
                         **{k: round(float(data[k]), 4) for k in ('mean_std', 'median_std',
                                                                  'max_std')},
                         'seconds': data.get('seconds'), 'file': f'{name}.json'})
    summary = {'what': 'standard deviation of observed Q_o* over 10 noisy frames of each of '
                       '50 unchanged sim heaps (8 objects, heap seeds 0..49)',
               'command': 'python scripts/quality_noise_floor.py --heaps 50 --frames 10 FLAGS '
                          '--out docs/results/quality_noise/NAME.json',
               'code': 'made by make study (docs/results/make_study.json, config.json: the '
                       'commit)',
               'target': 'mean standard deviation <= 0.05 (issue 12)', 'settings': settings}
    with open(os.path.join(folder, 'summary.json'), 'w') as f:
        f.write(json.dumps(summary, indent=1) + '\n')


def check_provenance(root: str, folder: str, commit: str) -> None:
    """Raise RuntimeError unless ``folder``'s config.json records ``commit``, not dirty."""
    path = os.path.join(root, folder, 'config.json')
    try:
        with open(path) as f:
            source = json.load(f).get('source', {})
    except (OSError, ValueError) as err:
        raise RuntimeError(f'expected {path} with the source commit, got {err}') from err
    if source.get('commit') != commit or source.get('dirty') is not False:
        raise RuntimeError(f'expected {path} to record commit {commit} and dirty false, got '
                           f'{source}')


def shown(command: list) -> str:
    """A command line as recorded: this interpreter written as ``python``."""
    return ' '.join(PY if c == sys.executable else c for c in command)


def write_stamp(root: str, folder: str, commit: str, commands: list) -> None:
    """config.json of a folder whose tool records no source."""
    with open(os.path.join(root, folder, 'config.json'), 'w') as f:
        json.dump({'command': [shown(c) for c in commands], 'made_by': 'make study',
                   'source': {'commit': commit, 'dirty': False}}, f, indent=2)


def _record(root: str) -> dict:
    try:
        with open(os.path.join(root, RECORD)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def _save_record(root: str, record: dict, stage: str) -> None:
    """Write ``record`` with ``stage``'s entry merged into the record on disk.

    Entries of other stages on disk at the same commit (another ``--resume`` process's)
    are kept; a record of another commit is replaced.
    """
    saved = _record(root)
    if saved.get('commit') == record['commit']:
        saved['stages'] = {**saved.get('stages', {}),
                           stage: record['stages'][stage]}
        record = {**record, 'stages': saved['stages']}
    with open(os.path.join(root, RECORD), 'w') as f:
        json.dump(record, f, indent=2)


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


def prepare_commands(root: str, stage: Stage, workers: int, resume: bool,
                     from_heaps: bool) -> tuple:
    """The stage's command lines and {study folder: its committed heaps file}.

    ``resume`` appends ``--resume`` to the study commands (``stage.studies``) and those of
    :data:`RESUMABLE` modules; ``from_heaps`` maps every
    study folder that holds a ``heaps.jsonl.gz`` to it (run_stage copies it away before
    the folder is replaced and passes ``--heaps-file``).
    """
    commands = [expand(c, workers) for c in stage.commands]
    saved = {}
    for i, c in enumerate(commands):
        out = c[c.index('--out') + 1]
        study = c[1:3] == ['-m', 'push_experiment.cli'] and out in stage.studies
        if resume and (study or c[1] == '-m' and c[2] in RESUMABLE):
            commands[i] = c + ['--resume']
        if not study:
            continue
        heaps = os.path.join(root, out, 'heaps.jsonl.gz')
        if from_heaps and os.path.exists(heaps):
            saved[out] = heaps
    return commands, saved


def run_stage(root: str, stage: Stage, commit: str, workers: int, resume: bool,
              from_heaps: bool, dry_run: bool, stream) -> dict:
    """Run one stage; returns its record entry."""
    commands, saved = prepare_commands(root, stage, workers, resume, from_heaps)
    for c in commands:
        print('$ ' + ' '.join(c), file=stream, flush=True)
    if dry_run:
        return {'commands': [shown(c) for c in commands], 'status': 'dry run'}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for out, path in list(saved.items()):
            saved[out] = shutil.copy(path, os.path.join(tmp, f'{len(os.listdir(tmp))}.jsonl.gz'))
        if not resume:
            for out in stage.outputs:
                path = os.path.join(root, out)
                if os.path.isdir(path):
                    kept = {name: open(os.path.join(path, name), 'rb').read()
                            for name in KEPT_FILES if os.path.isfile(os.path.join(path, name))}
                    shutil.rmtree(path)
                    if kept:
                        os.makedirs(path)
                    for name, data in kept.items():
                        with open(os.path.join(path, name), 'wb') as f:
                            f.write(data)
                elif os.path.exists(path):
                    os.remove(path)
        for c in commands:
            out = c[c.index('--out') + 1] if '--out' in c else ''
            if out in saved:
                c = c + ['--heaps-file', saved[out]]
            subprocess.run(c, cwd=root, check=True)
    if stage.post:
        globals()[stage.post](root)
    for folder in stage.stamp:
        write_stamp(root, folder, commit, commands)
    for out in stage.outputs:
        if os.path.isdir(os.path.join(root, out)):
            check_provenance(root, out, commit)
    return {'commands': [shown(c) for c in commands], 'outputs': list(stage.outputs),
            'seconds': round(time.perf_counter() - start, 1), 'finished': _now(),
            'status': 'done', 'note': stage.note}


def main(argv=None) -> int:
    """Command line (``make study``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--stages', nargs='+', default=None, choices=stage_names(),
                   help='only these stages (default: all, in order)')
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--list', action='store_true', help='list the stages and exit')
    p.add_argument('--dry-run', action='store_true', help='print the commands only')
    p.add_argument('--resume', action='store_true', help='continue an interrupted run')
    p.add_argument('--from-committed-heaps', action='store_true',
                   help='studies re-run on their committed heaps.jsonl.gz (no Algorithm 1)')
    p.add_argument('--root', default=None, help='repository root (default: this checkout)')
    args = p.parse_args(argv)
    root = args.root or git(os.path.dirname(os.path.realpath(__file__)),
                            'rev-parse', '--show-toplevel').strip()
    selected = [s for s in STAGES if args.stages is None or s.name in args.stages]
    if args.list:
        for s in STAGES:
            print(f'{s.name}: {", ".join(s.outputs)}' + (f' ({s.note})' if s.note else ''))
        return 0
    try:
        commit = check_clean(root, allow_results=args.resume)
    except RuntimeError as err:
        print(f'make study: {err}', file=sys.stderr)
        return 2
    record = _record(root) if args.resume else {}
    if record.get('commit') not in (None, commit):
        record = {}
    record.update({'commit': commit, 'dirty': False, 'workers': args.workers})
    record.setdefault('started', _now())
    record.setdefault('stages', {})
    for stage in selected:
        entry = record['stages'].get(stage.name, {})
        if args.resume and entry.get('status') == 'done':
            print(f'== {stage.name}: done at {commit[:8]}, skipped', flush=True)
            continue
        # Only a stage started at this commit continues; one never started runs fresh.
        resumed = args.resume and bool(entry)
        try:
            if check_clean(root, allow_results=True) != commit:
                raise RuntimeError(f'expected HEAD {commit}: the checkout moved during the run')
            print(f'== {stage.name}' + (' (resumed)' if resumed else ''), flush=True)
            if not args.dry_run:
                record['stages'][stage.name] = {'status': 'started', 'started': _now()}
                _save_record(root, record, stage.name)
            record['stages'][stage.name] = run_stage(
                root, stage, commit, args.workers, resumed, args.from_committed_heaps,
                args.dry_run, sys.stdout)
        except (RuntimeError, subprocess.CalledProcessError) as err:
            record['stages'][stage.name] = {'status': f'failed: {err}', 'finished': _now()}
            if not args.dry_run:
                _save_record(root, record, stage.name)
            print(f'make study: stage {stage.name} failed: {err}', file=sys.stderr)
            return 1
        if not args.dry_run:
            _save_record(root, record, stage.name)
    return 0


if __name__ == '__main__':
    sys.exit(main())
