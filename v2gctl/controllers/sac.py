"""Phase 2: a trained SAC policy deployed as a controller (``--controller sac``).

The policy is the one shipped in ``policies/`` for the scenario's feeder and hub set (the
paper's phase 1; ``--option policy=day`` for the one trained on fleet days;
``--option policy=shared`` for the shared-weights one that runs on any feeder and hub set), or
``--option policy=PATH`` (a ``.json`` or ``.pt`` written by ``v2gctl train --phase1``). The
observation is built from the hour's idle solve by the same function as in training, and the
deterministic action (the actor's mean, squashed) is returned. With EV constraints on, the day
simulation passes these requests through the fleet allocation like any controller's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from v2gctl.controllers.base import Controller, ControllerContext, Observation
from v2gctl.controllers.base import raise_unknown_options as _reject
from v2gctl.errors import ConfigError
from v2gctl.resources import user_path


def find_shipped_policy(feeder: str, hubs: tuple[str, ...], episode: str = "random") -> Path:
    """The shipped policy trained for this feeder master file and hub list (in order), on
    ``episode`` episodes (``random``: the paper's phase 1; ``day``: fleet days)."""
    from v2gctl.resources import shipped_dir
    from v2gctl.rl.policy_files import is_shared, read_metadata

    folder = shipped_dir("policies")
    offered = []
    for meta_path in sorted(folder.glob("*.json")):
        meta = read_metadata(meta_path)
        if meta.get("episode", "random") != episode or is_shared(meta):
            continue
        offered.append(f"{Path(meta['feeder_master']).name}:{','.join(meta['hubs'])}")
        if meta["feeder_master"] == Path(feeder).name and tuple(meta["hubs"]) == hubs:
            return meta_path
    how = " --episode day --reward hours --observation day-fleet" if episode == "day" else ""
    kind = "fleet-day " if episode == "day" else ""
    raise ConfigError(
        f"no shipped {kind}SAC policy for feeder {Path(feeder).name} with hubs "
        f"{','.join(hubs)}; shipped: {'; '.join(offered) or 'none'} (train one: v2gctl train "
        f"--phase1 --feeder {_feeder_argument(feeder)} --hubs {','.join(hubs)}{how} --output RUN,"
        " then --option policy=RUN/policy.json)"
    )


def _feeder_argument(feeder: str) -> str:
    """``--feeder``'s value for the suggested command: the shipped name, else the path."""
    import shlex

    from v2gctl.resources import SHIPPED_FEEDERS, resolve_feeder

    same = [n for n in SHIPPED_FEEDERS if resolve_feeder(n) == Path(feeder)]
    return same[0] if same else shlex.quote(str(feeder))


#: ``--option policy=`` names of the shipped policies, by the episodes they were trained on.
SHIPPED_KINDS = {"paper": "random", "day": "day"}
#: ``--option policy=shared``: the shipped shared-weights policy, for any feeder and hub set.
SHARED = "shared"


def find_shared_policy() -> Path:
    """The shipped shared-weights policy (metadata ``actor`` ``shared``)."""
    from v2gctl.resources import shipped_dir
    from v2gctl.rl.policy_files import is_shared, read_metadata

    for meta_path in sorted(shipped_dir("policies").glob("*.json")):
        if is_shared(read_metadata(meta_path)):
            return meta_path
    raise ConfigError(
        "no shared-weights SAC policy is shipped (train one: v2gctl train --phase1 --policy "
        "shared --observation hub-local --output RUN, then --option policy=RUN/policy.json)"
    )


class SACController(Controller):
    """Deterministic SAC actor; option ``policy``: ``paper`` (default; the shipped phase-1
    policy), ``day`` (the shipped policy trained on fleet days, ``train --episode day``),
    ``shared`` (the shipped shared-weights policy: any feeder and hub set) or a
    ``.json``/``.pt`` path."""

    description = (
        "SAC policy (phase 2): shipped for hubs 890 and 890,844,832,830,860; "
        "policy=shared for any feeder and hubs"
    )

    def __init__(self, context: ControllerContext, **options: str) -> None:
        super().__init__(context)
        _reject(type(self).__name__, options, ("policy",))
        from v2gctl.rl.policy_files import check_compatible, load_policy

        choice = options.get("policy", "paper")
        if choice == SHARED:
            path = find_shared_policy()
        elif choice in SHIPPED_KINDS:
            path = find_shipped_policy(context.feeder, context.hub_buses, SHIPPED_KINDS[choice])
        else:
            path = user_path(choice)
        self.policy = load_policy(path)
        check_compatible(
            self.policy.metadata,
            feeder=context.feeder,
            hubs=context.hub_buses,
            node_names=context.node_names,
            where=str(path),
        )
        self._p_max = np.array([h.p_max_kw for h in context.hubs])

    def act(self, observation: Observation) -> np.ndarray:
        return self.policy.act(
            observation.node_voltages_pu,
            observation.load_multiplier,
            hour=observation.hour,
            fleet=observation.fleet,
            profile=self.context.profile,
            hub_nodes=self.context.hub_node_indices,
            p_max_kw=self._p_max,
        )
