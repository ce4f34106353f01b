"""Draw a few procedural maps, with each agent's start and goal, as SVG files.

    .venv/bin/python scripts/draw_procedural.py [--scenario procedural] [--seeds 1 2 3 4]
        [--agents 40] [--out docs/figures]

Each seed builds a one-world World on the scenario and resets it, so the pictures show
exactly what a reset with that seed gives: obstacles grey, starts as blue dots, goals as
red crosses, each start joined to its goal by its navmesh path (thin line). Files are
written as ``<out>/<scenario>-<seed>.svg``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from swarmnav_server.sim.config import WorldConfig
from swarmnav_server.sim.scenario import resolve_scenario
from swarmnav_server.sim.world import World

PIXELS = 480  # side of the picture


def svg(world: World) -> str:
    """One world's layout, starts, goals and planned paths as an SVG document."""
    layout = world.layouts[0]
    h = layout.half_size
    scale = PIXELS / layout.size

    def point(p: np.ndarray) -> str:
        return f"{(p[0] + h) * scale:.2f},{(h - p[1]) * scale:.2f}"

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{PIXELS}" height="{PIXELS}" '
        f'viewBox="0 0 {PIXELS} {PIXELS}">',
        f'<rect width="{PIXELS}" height="{PIXELS}" fill="#fafafa" stroke="#333" stroke-width="2"/>',
    ]
    for polygon in layout.obstacles:
        parts.append(f'<polygon points="{" ".join(point(p) for p in polygon)}" fill="#777"/>')
    paths = world.waypoints
    for agent in range(world.agent_count):
        route = paths[agent, : world.waypoint_count[agent]]
        line = " ".join(point(p) for p in route)
        parts.append(f'<polyline points="{line}" fill="none" stroke="#9ab" stroke-width="0.8"/>')
    r = world.config.agent_radius * scale
    for start, goal in zip(world.starts, world.goals, strict=True):
        x, y = point(start).split(",")
        parts.append(f'<circle cx="{x}" cy="{y}" r="{max(r, 2.0):.2f}" fill="#2464c8"/>')
        gx, gy = (float(v) for v in point(goal).split(","))
        d = max(r, 2.0)
        parts.append(
            f'<path d="M{gx - d:.2f},{gy - d:.2f}L{gx + d:.2f},{gy + d:.2f}M{gx - d:.2f},{gy + d:.2f}'
            f'L{gx + d:.2f},{gy - d:.2f}" stroke="#c82424" stroke-width="1.5"/>'
        )
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="procedural")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--agents", type=int, default=None, help="default: the scenario's")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    scenario = resolve_scenario(args.scenario)
    args.out.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:
        world = World(scenario, WorldConfig(), agent_count=args.agents, seed=seed)
        world.reset()
        path = args.out / f"{scenario.name}-{seed}.svg"
        path.write_text(svg(world))
        print(f"{path}: {len(world.layouts[0].obstacles)} obstacles, {world.agent_count} agents")


if __name__ == "__main__":
    main()
