"""`v2gctl train --phase1`: train a SAC policy on the feeder (phase 2 is `simulate`)."""

from __future__ import annotations

import json
from typing import Any

import click

from v2gctl.cli_options import FORMATS, output_help


@click.command()
@click.option("--phase1", is_flag=True, required=True, help="Phase 1: SAC on the feeder env.")
@click.option(
    "--hubs",
    default="890",
    show_default=True,
    help="Comma-separated hub buses, or auto:N (sited for the highest-peak day of --profiles).",
)
@click.option("--feeder", default="ieee34", show_default=True, help="Feeder name or master path.")
@click.option("--steps", type=int, default=20_000, show_default=True, help="Total env steps.")
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of SAC and the env: the same seed gives the same weights.",
)
@click.option(
    "--reward",
    default="paper",
    show_default=True,
    help="paper, mean_aware, energy_aware or hours.",
)
@click.option(
    "--observation",
    default="paper",
    show_default=True,
    help="paper, centered, day-fleet, day-forecast or hub-local (with --policy shared).",
)
@click.option(
    "--policy",
    type=click.Choice(["mlp", "shared"]),
    default="mlp",
    show_default=True,
    help="mlp: the paper's actor over the whole observation; shared: one actor network for "
    "every hub's local features (--observation hub-local; --net-arch is the per-hub "
    "network's), so the policy runs on any hub set and feeder.",
)
@click.option(
    "--episode",
    type=click.Choice(["random", "day"]),
    default="random",
    show_default=True,
    help="random: the paper's env, a new λ each step; day: one simulated day per episode "
    "with the EV fleet in the loop (use with --reward hours --observation day-fleet).",
)
@click.option("--fleet", default="default", show_default=True, help="Fleet file of --episode day.")
@click.option(
    "--profiles",
    default="mild,aggressive",
    show_default=True,
    help="Day profiles (names or CSV paths) that --episode day draws its days from.",
)
@click.option(
    "--day-variation",
    type=float,
    default=0.0,
    show_default=True,
    help="--episode day: the share of days whose shape is varied (λ curve shifted -2..+5 h, "
    "a midday participation dip of 0-70 %), demonstrations too.",
)
@click.option(
    "--demonstrations",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="--episode day: oracle days to warm-start from (behaviour cloning of the actor, "
    "expert transitions in the replay buffer); cached in --demo-cache.",
)
@click.option("--bc-steps", type=click.IntRange(min=0), default=3000, show_default=True)
@click.option(
    "--bc-target",
    type=click.Choice(["action", "pre-tanh"]),
    default="action",
    show_default=True,
    help="Behaviour cloning fits the action, or the actor's mean to the action's atanh.",
)
@click.option(
    "--critic-warmup",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="SAC updates of the critics on the demonstrations, the cloned actor held.",
)
@click.option(
    "--demo-margin",
    type=float,
    default=3e-4,
    show_default=True,
    help="How far above 0.95 pu the oracle fixes an hour in the demonstrations.",
)
@click.option(
    "--demo-cache",
    type=click.Path(),
    default="v2gctl-runs/demonstrations",
    help=output_help("Cached oracle days (shared).", "v2gctl-runs/demonstrations"),
)
@click.option("--lam-min", type=float, default=0.1, show_default=True, help="Lowest λ drawn.")
@click.option("--lam-max", type=float, default=4.0, show_default=True, help="Highest λ drawn.")
@click.option("--episode-length", type=int, default=100, show_default=True, help="Steps/episode.")
@click.option("--p-max-kw", type=float, default=500.0, show_default=True, help="Hub kW rating.")
@click.option("--q-max-kvar", type=float, default=400.0, show_default=True, help="Hub kvar rating.")
@click.option("--hub-vminpu", type=float, default=0.9, show_default=True, help="Generator vminpu.")
@click.option("--learning-rate", type=float, default=3e-4, show_default=True)
@click.option("--batch-size", type=int, default=256, show_default=True)
@click.option("--gamma", type=float, default=0.99, show_default=True, help="Discount factor.")
@click.option("--buffer-size", type=int, default=1_000_000, show_default=True)
@click.option("--net-arch", default="256,256", show_default=True, help="Hidden layer sizes.")
@click.option("--tau", type=float, default=0.005, show_default=True)
@click.option("--learning-starts", type=int, default=100, show_default=True)
@click.option("--train-freq", type=int, default=1, show_default=True)
@click.option("--gradient-steps", type=int, default=1, show_default=True)
@click.option(
    "--torch-threads",
    type=int,
    default=1,
    show_default=True,
    help="Fixed torch thread count (part of what makes weights reproducible).",
)
@click.option("--checkpoint-every", type=int, default=5_000, show_default=True)
@click.option(
    "--output", type=click.Path(), help=output_help("Run folder.", "v2gctl-runs/train/...")
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue the run in --output from its last checkpoint, with its config.json "
    "(only a larger --steps is taken from the command line).",
)
@click.option("--force", is_flag=True, help="Train afresh into a non-empty --output folder.")
@click.option("--progress/--no-progress", default=True, help="Progress bar on stderr.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="table", show_default=True)
@click.option("--debug", is_flag=True, help="Show the Python traceback on errors.")
def train(
    phase1: bool,
    hubs: str,
    net_arch: str,
    profiles: str,
    demo_cache: str,
    output: str | None,
    resume: bool,
    force: bool,
    progress: bool,
    fmt: str,
    debug: bool,
    **kw: Any,
) -> None:
    """Train SAC (phase 1) and write a run folder with the deployable policy."""
    import shlex
    import shutil

    from v2gctl.errors import ConfigError
    from v2gctl.hubs import parse_hub_spec
    from v2gctl.outputs import DEFAULT_ROOT, prepare_output_dir, slug
    from v2gctl.resources import user_path
    from v2gctl.rl.training import TrainConfig, TrainingInterrupted, load_run_config
    from v2gctl.rl.training import train as run_training

    if resume:
        if output is None:
            raise ConfigError("--resume needs --output RUN_FOLDER (the run to continue)")
        run = user_path(output)
        config = load_run_config(run)
        if kw["steps"] > config.steps:
            config = TrainConfig.from_dict({**config.as_dict(), "steps": kw["steps"]})
    else:
        try:
            arch = tuple(int(n) for n in net_arch.split(","))
        except ValueError:
            raise ConfigError(f"--net-arch {net_arch!r} is not a list of integers") from None
        kw["hubs"] = parse_hub_spec(hubs)
        kw["profiles"] = tuple(p.strip() for p in profiles.split(",") if p.strip())
        config = TrainConfig(net_arch=arch, **kw)
        default = DEFAULT_ROOT / "train" / slug("-".join(config.hubs), f"seed{config.seed}")
        run = prepare_output_dir(output, default, force=force)
        shutil.rmtree(run / "checkpoints", ignore_errors=True)
    ctx = click.get_current_context()
    try:
        result = run_training(
            config,
            run,
            resume=resume,
            progress=progress,
            argv=_typed_arguments(ctx),
            demo_cache=user_path(demo_cache),
        )
    except TrainingInterrupted as stop:
        if debug:
            raise
        again = shlex.join(["v2gctl", "train", "--phase1", "--resume", "--output", str(run)])
        click.echo(
            f"v2gctl: interrupted at step {stop.steps}; checkpoint {stop.checkpoint}\n"
            f"v2gctl: continue with: {again}",
            err=True,
        )
        ctx.exit(130)
    summary = {
        "run": str(result.run),
        "policy": str(result.policy),
        "steps": result.steps,
        "command": config.command(),
    }
    # Wall time goes to stderr: stdout is the same for the same command and seed.
    click.echo(
        f"v2gctl: trained to step {result.steps} in {result.wall_s:.1f} s "
        f"({result.steps_per_s:.1f} steps/s)",
        err=True,
    )
    if fmt == "json":
        click.echo(json.dumps(summary, sort_keys=True))
    elif fmt == "csv":
        click.echo(",".join(summary))
        click.echo(",".join(str(v) for v in summary.values()))
    else:
        for key, value in summary.items():
            click.echo(f"{key:12s} {value}")


def _typed_arguments(ctx: click.Context) -> list[str]:
    """The options given on the command line (not defaults), as they would be typed."""
    from click.core import ParameterSource

    args = [ctx.info_name or "train"]
    for param in ctx.command.params:
        if not isinstance(param, click.Option) or param.name is None:
            continue
        if ctx.get_parameter_source(param.name) is not ParameterSource.COMMANDLINE:
            continue
        value = ctx.params[param.name]
        if param.is_flag:
            names = param.opts if value else param.secondary_opts or param.opts
            args.append(names[0])
        else:
            args += [param.opts[0], str(value)]
    return args
