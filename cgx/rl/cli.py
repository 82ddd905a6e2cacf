"""``cgx methods``: the method presets, PPO settings and weight schedules, from cgx.rl.methods."""

from __future__ import annotations

import typer
from rich.markup import escape


def register(app: typer.Typer) -> None:
    @app.command("methods")
    def methods_cmd(
        ctx: typer.Context,
        as_json: bool = typer.Option(False, "--json", help="Print as JSON."),
    ) -> None:
        """List the method presets (ppo, ppo+ws, mc, mc+ws, mc+ws-noexp) with their weights and PPO settings.

        The weights are experiments.yaml's `weights:` section (the paper's by default), so
        `cgx --set weights.initial.exploration=0.5 methods` shows what that override would train."""
        from cgx.console import console, get_config, print_json, user_errors
        from cgx.rl import methods as m

        cfg = user_errors(get_config)(ctx)
        info = m.describe(cfg.weights)
        if as_json:
            print_json(info)
            return
        from rich.table import Table

        configured = info["configured_weights"]
        lo, hi = configured["window"] if configured else info["window"]["fraction_of_run"]
        table = Table(title="cgx methods", show_lines=False)
        for col in ("method", "critic heads", "task", "exploration", "regularisation"):
            table.add_column(col)
        for name, p in info["presets"].items():
            cells = []
            for g in m.GROUP_NAMES:
                spec = p["schedules"].get(g)
                if spec is None:
                    cells.append("-")
                elif spec["kind"] == "constant":
                    cells.append(f"{spec['value']:g}")
                else:
                    cells.append(f"{spec['from']:g} -> {spec['to']:g}")
            table.add_row(name, ", ".join(p["critic_heads"]), *cells)
        console.print(table)
        for name, p in info["presets"].items():
            console.print(f"  [bold]{name}[/]: {escape(p['description'])}", highlight=False)
        w = info["window"]
        console.print(
            f"schedule window: linear between {lo:.3g} and {hi:.3g} of the run's updates "
            f"(paper: {w['paper_updates'][0]}..{w['paper_updates'][1]} of {w['paper_total_updates']})"
        )
        if configured:
            console.print(f"[yellow]not the paper's weights[/] ({cfg.source} weights: / --set): initial "
                          f"{configured['initial']}, final {configured['final']}", highlight=False, soft_wrap=True)
        console.print("PPO: " + ", ".join(f"{k}={v}" for k, v in info["ppo"].items()))
        console.print("multi-critic: " + ", ".join(f"{k}={v}" for k, v in info["multi_critic"].items()))
        for k, v in info["networks"].items():
            console.print(f"network {k}: {v}")
