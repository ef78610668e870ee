"""Before/after images of pushes (the paper's Figs. 4 and 5), drawn headless.

For every policy the best and the worst heap by overall gain (ties: the lower heap id)
are replayed: the saved heap is restored, rendered top-down (pybullet's CPU renderer,
the cell's default camera pose), the recorded push is executed again (deterministic:
same state, same push, same physics), and the settled heap is rendered. The push is
drawn as an arrow projected through the camera's pinhole model.
"""

from dataclasses import replace
import os

import numpy as np
import pandas as pd

from push_experiment.dataset import Scenario

IMAGE_SIZE = (480, 360)


def camera_params(cell, size=IMAGE_SIZE):
    """The cell's camera at the default top-down pose with ``size`` (width, height)."""
    from push_sim.camera import CameraParams
    return replace(cell.config.camera, width=int(size[0]), height=int(size[1]),
                   sensor_to_bin=CameraParams().sensor_to_bin)


def render_rgb(cell, params) -> np.ndarray:
    """(h, w, 3) uint8 colour image of the cell from ``params``."""
    import pybullet
    from push_sim import camera
    _, _, rgba, _, _ = pybullet.getCameraImage(
        params.width, params.height, viewMatrix=camera.view_matrix(params.sensor_to_bin),
        projectionMatrix=camera.projection_matrix(params),
        renderer=pybullet.ER_TINY_RENDERER, physicsClientId=cell.client)
    return np.asarray(rgba, dtype=np.uint8).reshape(params.height, params.width, 4)[..., :3]


def pixels_from_points(points_bin, params) -> np.ndarray:
    """Project (n, 3) bin-frame points to (n, 2) pixel coordinates (u right, v down)."""
    from push_sim import camera
    from push_core.frames import matrix_from_pose
    pts = np.asarray(points_bin, dtype=np.float64).reshape(-1, 3)
    bin_T_sensor = matrix_from_pose(params.sensor_to_bin)
    p = (pts - bin_T_sensor[:3, 3]) @ bin_T_sensor[:3, :3]
    fx, fy, cx, cy = camera.intrinsics(params)
    return np.stack([fx * p[:, 0] / p[:, 2] + cx, fy * p[:, 1] / p[:, 2] + cy], axis=1)


def replay_push(cell, scenario: Scenario, start, end, params) -> tuple:
    """Restore, render, execute the push, render; returns (before, after) images."""
    cell.restore(scenario.state)
    before = render_rgb(cell, params)
    if np.all(np.isfinite(start)) and np.all(np.isfinite(end)):
        cell.execute_push(np.asarray(start), np.asarray(end))
    return before, render_rgb(cell, params)


def draw_push_figure(before, after, start, end, params, title: str, path: str) -> None:
    """Side-by-side before/after with the push arrow on both; PNG at ``path``."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    for ax, image, name in zip(axes, (before, after), ('before', 'after')):
        ax.imshow(image)
        ax.set_title(name, fontsize=9)
        ax.axis('off')
        if np.all(np.isfinite(start)) and np.all(np.isfinite(end)):
            (u0, v0), (u1, v1) = pixels_from_points([start, end], params)
            ax.annotate('', xy=(u1, v1), xytext=(u0, v0),
                        arrowprops={'arrowstyle': '->', 'color': 'red', 'lw': 2})
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def best_and_worst(rows: pd.DataFrame) -> list[tuple[str, str, pd.Series]]:
    """(policy, 'best'|'worst', row) by overall gain for every policy; ties: lower heap id."""
    out = []
    for policy, part in rows.groupby('policy', sort=True):
        part = part.sort_values(['heap_id'])
        best = part.loc[part['overall_gain'].idxmax()]
        worst = part.loc[part['overall_gain'].idxmin()]
        out += [(policy, 'best', best), (policy, 'worst', worst)]
    return out


def write_push_images(out_dir: str, rows: pd.DataFrame, scenarios: dict, world) -> list:
    """Figs. 4 and 5: ``images/<policy>_<best|worst>_heap<id>.png`` under ``out_dir``.

    Parameters
    ----------
    out_dir : str
    rows : DataFrame
        The rollout table.
    scenarios : dict
        heap_id -> Scenario.
    world : rollout.StudyWorld

    Returns
    -------
    list of str
        Paths written.
    """
    folder = os.path.join(out_dir, 'images')
    os.makedirs(folder, exist_ok=True)
    for name in os.listdir(folder):
        # Images of an earlier run of this folder (other best/worst heaps) would mislead.
        if name.endswith('.png') and ('_best_heap' in name or '_worst_heap' in name):
            os.remove(os.path.join(folder, name))
    params = camera_params(world.cell)
    paths = []
    for policy, which, row in best_and_worst(rows):
        heap_id = int(row['heap_id'])
        start = row[['push_start_x', 'push_start_y', 'push_start_z']].to_numpy(float)
        end = row[['push_end_x', 'push_end_y', 'push_end_z']].to_numpy(float)
        before, after = replay_push(world.cell, scenarios[heap_id], start, end, params)
        path = os.path.join(folder, f'{policy}_{which}_heap{heap_id:06d}.png')
        title = (f'{policy}, {which} heap {heap_id}: Q_o* {row["q_overall_before"]:.2f} -> '
                 f'{row["q_overall_after"]:.2f} (gain {row["overall_gain"]:+.2f})')
        draw_push_figure(before, after, start, end, params, title, path)
        paths.append(path)
    return paths
