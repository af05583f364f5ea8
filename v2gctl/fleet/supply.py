"""FleetSupply: the EV fleet behind each hub, as a :class:`v2gctl.supply.HubSupply`.

Per hour the simulation calls ``start_hour`` (plug in the EVs available, compute their power
capability for the hour), then ``limit`` as often as it likes (pure: the paper's rho scaling
against the cached capability), then ``commit`` once (split the hub's battery power over its
EVs, step SOC exactly, drive the absent EVs, age every battery). At the end of the day
``hourly_columns`` reduces the committed hours to the per-hub result columns in one pass, and
``next_day`` starts the next day on the same fleet (overnight recharge, wear carried over).
State lives in arrays of shape ``(n_hubs, evs_per_hub)``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from v2gctl.controllers.base import FleetView
from v2gctl.fleet import ageing, allocation, availability, battery
from v2gctl.fleet.config import FleetConfig
from v2gctl.hubs import Hub
from v2gctl.supply import Dispatch, is_idle

_ZERO = np.array(0.0)
#: ``x.sum(axis)`` without its Python layer (the same reduction), for the day's many sums.
_add = np.add.reduce


class FleetSupply:
    """Hubs limited by their EVs: availability, SOC/SOH-dependent power, the paper's rho."""

    def __init__(self, cfg: FleetConfig, hubs: tuple[Hub, ...], seed: int = 0) -> None:
        self.cfg = cfg
        self.hubs = hubs
        self.p_max = np.array([h.p_max_kw for h in hubs], dtype=float)
        self.q_max = np.array([h.q_max_kvar for h in hubs], dtype=float)
        self.pack = battery.PackModel(cfg)
        self._drawn: tuple = (None,)
        # stored_kwh at soc_floor is k times this (computed elementwise, as over a full array).
        self._floor_integral = self.pack.integral(np.full(1, cfg.soc_floor))
        self._no_energy = np.zeros(len(hubs))
        self._no_energy.flags.writeable = False
        self._met = np.ones(len(hubs))  # rho of a request met in full (read-only: shared)
        #: Capability per EV and its per-hub sums with nobody plugged in, and no energy per
        #: EV (read-only: every such hour shares them).
        self._no_capability = (np.zeros((2, *self.shape)), np.zeros((2, len(hubs))))
        self._no_ev_energy = np.zeros(self.shape)
        for array in (self._met, *self._no_capability, self._no_ev_energy):
            array.flags.writeable = False
        #: Participation rate -> EVs plugged in, and the masks of one ranks array by count
        #: (see :meth:`_mask`): derived from what never changes, shared with copies.
        self._counts: dict[float, int] = {}
        self._masks_for: tuple = (None, {})
        self.reset(seed)

    def __deepcopy__(self, memo: dict) -> FleetSupply:
        """An independent copy in a few attribute copies: a day planner copies the fleet
        before every hour of every replay. Every state array is replaced, never changed in
        place (module docstring), so the copy shares them; only the holders that change are
        copied: the committed hours' log (a list) and the wear (its arrays are replaced on
        the object). The hour's lazily filled capability is shared: both fill it alike; so are
        the caches derived from what never changes (plug-in counts and masks)."""
        new = object.__new__(type(self))
        memo[id(self)] = new
        new.__dict__.update(self.__dict__)
        new._log = list(self._log)
        new.wear = copy.copy(self.wear)
        return new

    @property
    def shape(self) -> tuple[int, int]:
        return (len(self.hubs), self.cfg.evs_per_hub)

    def reset(self, seed: int) -> None:
        """Draw a new day's fleet: initial SOC and SOH, and the EVs' stay ranks."""
        # An integer seed always draws the same fleet: keep the last one's draw.
        if not isinstance(seed, int | np.integer) or self._drawn[0] != seed:
            cfg, shape = self.cfg, self.shape
            rng = np.random.default_rng(seed)
            soc = rng.uniform(cfg.soc_initial_min, cfg.soc_initial_max, shape)
            soh = rng.uniform(cfg.soh_initial_min, cfg.soh_initial_max, shape)
            ranks = availability.stay_ranks(rng, *shape)
            lost = 1.0 - soh
            wear = ageing.AgeingState.from_losses(
                cfg.calendar_share * lost, (1.0 - cfg.calendar_share) * lost
            )
            self._drawn = (seed, soc, ranks, wear)
        _, self.soc, self.ranks, wear = self._drawn
        #: Capacity lost so far to calendar and cycle ageing (its arrays are replaced, never
        #: changed in place: sharing the drawn state's is safe).
        self.wear = ageing.AgeingState(wear.u_cal, wear.u_cyc)
        self.soh = self.wear.soh()  # the drawn SOH, to rounding
        self._morning_soc = self.soc
        self.next_day(recharge=False)

    def next_day(self, *, recharge: bool = True) -> None:
        """Start a new day with the fleet as it is: SOH and wear carry over.

        ``recharge``: overnight, behind the meter, every EV below its first morning's SOC (the
        seed's draw) charges back to it; the energy (battery side) is the day's
        ``overnight_charge_kwh`` and its throughput ages the packs (cycle ageing; the night's
        calendar ageing is already in the day's 24 hours). Without it SOC carries over too.
        """
        #: SOH at the end of the last day: the day's ``soh_loss`` counts the night's wear too.
        self.soh_start = self.soh.copy()
        self.overnight_kwh = np.zeros(len(self.hubs))
        if recharge:
            self._recharge_overnight()
        self.soc_start = self.soc.copy()
        self._soh_morning = self.soh  # where the hourly SOH losses start
        self.soc_lo = self.soc.copy()
        self.soc_hi = self.soc.copy()
        self._log: list[_Hour] = []
        self._sums_for = -1  # the log length _hourly_energy last summed
        self._n_plugged = -1  # no mask yet (reset draws new ranks, then comes here)
        self._energy_for: tuple[np.ndarray, np.ndarray] | None = None
        self.start_hour(0, 0.0, 1.0)

    def _recharge_overnight(self) -> None:
        """Charge every EV below its first morning's SOC back to it (see :meth:`next_day`)."""
        target = np.maximum(self.soc, self._morning_soc)
        k, stored = self._stored_kwh()
        energy = np.maximum(k * self.pack.integral(target) - stored, 0.0)
        if not energy.any():
            return
        # The day's cycle closes: its depth runs from the day's lowest SOC to the target.
        dod = np.maximum(self.soc_hi, target) - self.soc_lo
        self.wear.advance(
            0.5 * (self.soc + target),
            dod,
            energy,
            capacity_kwh=self.cfg.capacity_kwh,
            dt_h=0.0,
            t_c=self.cfg.temperature_c,
        )
        self.soc, self.soh = target, self.wear.soh()
        self.overnight_kwh = energy.sum(axis=1)

    def start_hour(self, hour: int, participation: float, dt_h: float) -> None:
        """Plug in this hour's EVs; their capability for ``dt_h`` hours follows when asked."""
        self.active = participation > 0
        n_plugged = self._counts.get(participation)
        if n_plugged is None:
            n_plugged = availability.plugged_count(participation, self.cfg.evs_per_hub)
            self._counts[participation] = n_plugged
        if n_plugged != self._n_plugged:  # else the same EVs as last hour: keep the mask
            self.plugged, self._plugged_in, self._absent, self._away = self._mask(n_plugged)
            self._n_plugged = n_plugged
        # The state arrays are replaced by commit, never changed in place: the hour keeps them.
        self._hour = _Capability(self.soc, self.soh, self.plugged, n_plugged, dt_h)
        self._view: FleetView | None = None  # built when a controller first asks

    def _mask(self, n_plugged: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(plugged-in mask, plugged-in count per hub, 1.0 where absent and 0.0 where plugged
        in, the absent EVs' flat indices) with the ``n_plugged`` lowest stay ranks plugged in:
        the same few masks every hour of every day on one draw, so each is built once per
        ranks array (read-only: hours, days and copies share them)."""
        ranks, masks = self._masks_for
        if ranks is not self.ranks:  # a new draw (or a planner's placed state)
            ranks, masks = self._masks_for = (self.ranks, {})
        entry = masks.get(n_plugged)
        if entry is None:
            plugged = ranks < n_plugged  # availability.plugged_mask's comparison
            absent = ~plugged
            entry = (
                plugged,
                plugged.sum(axis=1),
                absent.astype(float),
                absent.ravel().nonzero()[0],
            )
            masks[n_plugged] = entry
            for array in entry:
                array.flags.writeable = False
        return entry

    def _capability(self, hour: _Capability | None = None) -> _Capability:
        """This hour's capability (or ``hour``'s), computed on first use: a controller that
        never looks at the fleet, in an idle hour, leaves it to :meth:`hourly_columns`, which
        computes every such hour of the day at once."""
        hour = hour or self._hour
        if hour.cap is None:
            if hour.n_plugged == 0:  # np.where(False, capability, 0.0) is 0.0 whatever it is
                hour.cap, hour.avail = self._no_capability
                return hour
            current = hour.soc is self.soc and hour.soh is self.soh
            energy = self._stored_kwh() if current else self._energy_of(hour.soc, hour.soh)
            partial = hour.n_plugged < self.cfg.evs_per_hub
            cap = self._plugged_capability(
                hour.soc, hour.soh, energy, hour.plugged if partial else None, hour.dt_h
            )
            hour.cap, hour.avail = cap, _add(cap, 2)
        return hour

    @property
    def cap_dis(self) -> np.ndarray:
        """Per EV, battery power it can discharge this hour, kW (0 for absent EVs)."""
        return self._capability().cap[0]

    @property
    def cap_ch(self) -> np.ndarray:
        """Per EV, battery power it can absorb this hour, kW (0 for absent EVs)."""
        return self._capability().cap[1]

    @property
    def p_dis_avail(self) -> np.ndarray:
        """Per hub, battery power its plugged-in EVs can discharge this hour, kW."""
        return self._capability().avail[0]

    @property
    def p_ch_avail(self) -> np.ndarray:
        """Per hub, battery power its plugged-in EVs can absorb this hour, kW."""
        return self._capability().avail[1]

    def _stored_kwh(self) -> tuple[np.ndarray, np.ndarray]:
        """(k, stored kWh) of the packs as they are, computed once per SOC/SOH state.

        The state arrays are replaced by each commit, never changed in place, so their
        identity says whether the cached values still hold.
        """
        if self._energy_for is None or (
            self._energy_for[0] is not self.soc or self._energy_for[1] is not self.soh
        ):
            self._energy = self._energy_of(self.soc, self.soh)
            self._energy_for = (self.soc, self.soh)
        return self._energy

    def _plugged_capability(
        self,
        soc: np.ndarray,
        soh: np.ndarray,
        energy: tuple[np.ndarray, np.ndarray],
        plugged: np.ndarray | None,
        dt_h: float,
    ) -> np.ndarray:
        """``[discharge, charge]`` per EV, kW, at ``soc``/``soh`` (any leading shape) with
        ``energy`` = (k, stored kWh); 0 where ``plugged`` is False (``None``: every EV is
        plugged in, and np.where(True, x, 0.0) would be x).

        ``np.where(plugged, cap, 0.0)`` is ``cap * plugged``, here in place at a fraction of its
        cost: the capability is finite and never -0.0 (each factor is clipped by
        ``np.maximum(x, 0.0)``, which gives +0.0 for -0.0), so times 1.0 it is itself and times
        0.0 it is +0.0."""
        cap = self.pack.capability(soc, soh, *energy, dt_h)
        return cap if plugged is None else np.multiply(cap, plugged, out=cap)

    def _energy_of(self, soc: np.ndarray, soh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(k, stored kWh) of packs at ``soc`` and ``soh`` (any shape, elementwise)."""
        k = self.pack.k(soh)
        return k, k * self.pack.integral(soc)

    def view(self) -> FleetView:
        """This hour's fleet as controllers see it (copies: they cannot change the state),
        computed when a controller first reads it."""
        if self._view is None:
            hour, plugged_in = self._hour, self._plugged_in

            def compute() -> FleetView:
                seen = self._capability(hour).avail.copy()
                return FleetView(
                    plugged_in=plugged_in.copy(),
                    mean_soc=hour.soc.sum(axis=1) / self.cfg.evs_per_hub,
                    p_discharge_avail_kw=seen[0],
                    p_charge_avail_kw=seen[1],
                )

            self._view = FleetView.deferred(compute)
        return self._view

    def limit(self, p_req_kw: np.ndarray, q_req_kvar: np.ndarray) -> Dispatch:
        if is_idle(p_req_kw, q_req_kvar):  # nothing asked: no capability needed
            p, q = np.array(p_req_kw, dtype=float), np.array(q_req_kvar, dtype=float)
            return _Unasked(p, q, self._met if p.shape == self._met.shape else np.ones(p.shape))
        p, q, rho = allocation.hub_dispatch(
            self.cfg,
            p_req_kw,
            q_req_kvar,
            self.p_max,
            self.q_max,
            self.p_dis_avail,
            self.p_ch_avail,
        )
        return Dispatch(p, q, rho)

    def commit(self, dispatch: Dispatch, dt_h: float) -> None:
        """Apply a dispatch for ``dt_h`` hours: split it over the EVs, step SOC, age."""
        cfg = self.cfg
        p_hub = self._no_energy  # the formula gives +0.0 for a zero delivery
        if type(dispatch) is not _Unasked and not is_idle(dispatch.p_kw, dispatch.q_kvar):
            p_hub = allocation.battery_power_kw(cfg, dispatch.p_kw, dispatch.q_kvar)
            p_hub = np.minimum(np.maximum(p_hub, -self.p_ch_avail), self.p_dis_avail)
        soc0 = soc1 = self.soc
        if p_hub is not self._no_energy and np.count_nonzero(p_hub):
            e_drive = self._driving_kwh(dt_h)
            e_v2g = allocation.split_over_evs(p_hub, self.cap_dis, self.cap_ch, self.soc, self.soh)
            e_v2g *= dt_h
            moved = e_v2g if e_drive is None else e_v2g + e_drive
            soc1 = self._soc_step(*self._stored_kwh(), moved, v2g=True)
            soc_mean, throughput = 0.5 * (soc0 + soc1), np.abs(moved)
        elif self.active and cfg.driving_kw != 0 and (drove := self._drive(dt_h)) is not None:
            # No V2G energy: e_v2g + e_drive is e_drive.
            e_v2g = None
            e_drive, soc1 = drove
            soc_mean = np.add(soc0, soc1)
            soc_mean *= 0.5  # 0.5 * (soc0 + soc1)
            throughput = e_drive  # np.abs(e_drive): driving energy is never negative or -0.0
        else:  # no energy moved: SOC stays exactly where it is
            # 0.5 * (s + s) is s exactly: an hour that moves nothing ages at the SOC it holds
            # (the same array hour after hour, which the calendar step caches on).
            e_v2g = e_drive = soc_mean = throughput = None
        self.wear.advance(
            soc0 if soc_mean is None else soc_mean,
            None if throughput is None else self.soc_hi - self.soc_lo,
            throughput,
            capacity_kwh=cfg.capacity_kwh,
            dt_h=dt_h,
            t_c=cfg.temperature_c,
        )
        self.soc = soc1
        self.soh = self.wear.soh()
        self._log.append(
            _Hour(dispatch, p_hub, e_v2g, e_drive, soc1, self.soh, self.plugged,
                  self._plugged_in, self._hour)
        )  # fmt: skip

    def _drive(self, dt_h: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(driving energy, SOC after it) of an hour without V2G energy, in which only the
        absent EVs move: computed for them alone (the formulas are elementwise), the
        plugged-in EVs' energy +0.0 and SOC kept exactly (as :meth:`_soc_step` keeps them).

        ``None`` when no absent EV moves (each drives +0.0 and its SOC comes back exactly):
        the hour is then one that moves nothing, as the afternoon is once every EV still
        away sits at its driving floor."""
        if self._n_plugged == 0:  # everybody is away: the whole arrays
            e_drive = self._driving_kwh(dt_h)
            return e_drive, self._soc_step(*self._stored_kwh(), e_drive, v2g=False)
        pack, soc0, away = self.pack, self.soc, self._away
        soc = soc0.take(away)
        k = pack.k(self.soh.take(away))
        stored = k * pack.integral(soc)
        drive = self._drive_energy(k, stored, dt_h)
        after = pack.soc_at(k, np.maximum(stored - drive, 0.0))
        if self._moves_nothing(drive, after, soc):
            return None
        e_drive = np.zeros(soc0.shape)
        e_drive.put(away, drive)
        soc1 = soc0.copy()
        soc1.put(away, after)
        self.soc_lo = np.minimum(self.soc_lo, soc1)
        return e_drive, soc1

    @staticmethod
    def _moves_nothing(drive: np.ndarray, after: np.ndarray, soc: np.ndarray) -> bool:
        """Whether the absent EVs, driving ``drive`` kWh from ``soc`` to ``after``, move
        nothing: every energy is then +0.0 (``drive >= +0.0``), as an hour's ``None`` stands
        for, the SOC array stays the very one it was and ``np.minimum(soc_lo, soc)`` is
        ``soc_lo`` (``soc_lo <= soc``): the hour ages as one in which nothing moves (nan
        never equals itself: it moves). Its cycle step is skipped as
        :func:`~v2gctl.fleet.ageing._moves_no_charge` skips it for SOCs inside [0, 1], where
        the fleet keeps them (drawn inside, driving only lowers them, V2G caps them at 1)."""
        return not np.count_nonzero(drive) and not np.count_nonzero(np.not_equal(after, soc))

    def _soc_step(
        self, k: np.ndarray, stored: np.ndarray, moved: np.ndarray, *, v2g: bool
    ) -> np.ndarray:
        """The SOC after ``moved`` kWh left each pack, exactly; records the day's SOC range.

        Without V2G energy only the absent EVs drive: the plugged-in ones keep their SOC
        exactly, and driving only discharges (never below ``soc_floor``).
        """
        cfg, soc0 = self.cfg, self.soc
        soc1 = self.pack.soc_at(k, np.maximum(stored - moved, 0.0))
        if not v2g:
            soc1 = np.where(self.plugged, soc0, soc1) if self._n_plugged > 0 else soc1
            self.soc_lo = np.minimum(self.soc_lo, soc1)
            return soc1
        # Rounding only: a full-capability step lands on the bound to within 1e-15.
        if self._n_plugged > 0:  # else np.where(self.plugged, bounded, soc1) is soc1
            lo = np.minimum(soc0, cfg.soc_min)
            bounded = np.minimum(np.maximum(soc1, lo), np.maximum(soc0, cfg.soc_max))
            soc1 = np.where(self.plugged, bounded, soc1)
        soc1 = np.minimum(soc1, 1.0)
        self.soc_lo = np.minimum(self.soc_lo, soc1)
        self.soc_hi = np.maximum(self.soc_hi, soc1)
        return soc1

    def hourly_columns(self) -> dict[str, np.ndarray]:
        """Per hour and hub since the day started: shape ``(hours, n_hubs)`` each.

        The per-EV reductions (means, energy sums) run once over the day's stacked arrays:
        numpy sums each row exactly as it would hour by hour.
        """
        log, n_ev = self._log, self.cfg.evs_per_hub
        if not log:
            return {key: np.zeros((0, len(self.hubs))) for key in HOURLY_COLUMNS}
        # The state before the first hour and after each: row h is hour h's start.
        soc = np.array([log[0].capability.soc] + [h.soc for h in log])
        soh = np.array([self._soh_morning] + [h.soh for h in log])
        plugged = np.array([h.plugged for h in log])
        n_plugged = np.array([h.plugged_in for h in log])
        out, into, drive = self._hourly_energy()
        avail = self._hourly_avail(soc, soh, plugged)
        # The four per-hub arrays of every hour in one stack: (hours, 4, n_hubs).
        hub = np.array([(h.dispatch.rho, h.dispatch.p_kw, h.dispatch.q_kvar, h.p_hub) for h in log])
        return {
            "rho": hub[:, 0],
            "ev_plugged": n_plugged,
            "fleet_mean_soc": _add(soc[1:], 2) / n_ev,
            "plugged_mean_soc": _masked_mean(soc[1:], plugged, n_plugged),
            "p_avail_kw": avail[:, 0],
            "p_charge_avail_kw": avail[:, 1],
            "p_sup_kw": hub[:, 1],
            "q_sup_kvar": hub[:, 2],
            "p_battery_kw": hub[:, 3],
            "energy_out_kwh": out,
            "energy_in_kwh": into,
            "driving_kwh": drive,
            "soh_loss": _add(soh[:-1] - soh[1:], 2) / n_ev,
            "fleet_mean_soh": _add(soh[1:], 2) / n_ev,
        }

    def deferred_columns(self) -> Callable[[], dict[str, np.ndarray]]:
        """:meth:`hourly_columns` of the day so far, from a copy of the fleet as it is (a few
        attribute copies: see :meth:`__deepcopy__`), computed when called."""
        return copy.deepcopy(self).hourly_columns

    def _hourly_avail(self, soc: np.ndarray, soh: np.ndarray, plugged: np.ndarray) -> np.ndarray:
        """Per hour ``[discharge, charge]`` capability of each hub, shape ``(hours, 2, n_hubs)``.

        The hours nobody asked about are computed together, a run of consecutive hours
        (:data:`CAPABILITY_HOURS` at most, whose arrays stay in cache) at a time: the formulas
        are elementwise, and numpy sums each EV row of the stacked arrays as it sums one
        hour's. ``soc``, ``soh`` and ``plugged`` are the day's stacks of
        :meth:`hourly_columns` (row h: hour h's start); an hour whose state is not that row
        (replaced between a commit and the next hour) is stacked from its own.
        """
        log, n_ev = self._log, self.cfg.evs_per_hub
        hours = [h.capability for h in log]
        rows_hold = all(
            c.soc is h.soc and c.soh is h.soh for c, h in zip(hours[1:], log, strict=False)
        ) and (hours[0].soh is self._soh_morning)
        todo = []  # the hours not yet computed with EVs plugged in
        for i, hour in enumerate(hours):
            if hour.cap is None:
                if hour.n_plugged == 0:
                    self._capability(hour)  # zeros
                else:
                    todo.append(i)
        start = 0
        while start < len(todo):
            # A run of consecutive hours of one step length, at most CAPABILITY_HOURS long.
            a, dt_h = todo[start], hours[todo[start]].dt_h
            end = start + 1
            while (
                end < len(todo)
                and end - start < CAPABILITY_HOURS
                and todo[end] == a + end - start
                and hours[todo[end]].dt_h == dt_h
            ):
                end += 1
            b = a + end - start
            run = hours[a:b]
            if rows_hold:
                s, h = soc[a:b], soh[a:b]
            else:
                s, h = np.array([c.soc for c in run]), np.array([c.soh for c in run])
            partial = any(c.n_plugged < n_ev for c in run)
            cap = self._plugged_capability(
                s, h, self._energy_of(s, h), plugged[a:b] if partial else None, dt_h
            )
            avail = _add(cap, -1)
            for i, hour in enumerate(run):
                hour.cap, hour.avail = cap[:, i], avail[:, i]
            start = end
        return np.array([h.avail for h in hours])

    def _hourly_energy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(V2G out of, V2G into the batteries, driving) per hour and hub, kWh.

        The results and the summary both ask: summed once per committed day.
        """
        if self._sums_for != len(self._log):
            zero = self._no_ev_energy
            v2g = [h.e_v2g for h in self._log]
            drive = _hub_sums([h.e_drive for h in self._log], zero.shape)
            if all(x is None for x in v2g):  # no V2G all day: np.maximum(-0.0, 0.0) is +0.0
                self._sums = (np.zeros(drive.shape), np.zeros(drive.shape), drive)
            else:
                v2g = _stacked(v2g, zero)
                sums = _add(np.maximum(v2g, 0.0), 2), _add(np.maximum(-v2g, 0.0), 2)
                self._sums = (*sums, drive)
            self._sums_for = len(self._log)
        return self._sums

    def _driving_kwh(self, dt_h: float) -> np.ndarray | None:
        """Energy each absent EV uses on the road this step (``None``: nobody drives)."""
        if not self.active or self.cfg.driving_kw == 0:
            return None
        drive = self._drive_energy(*self._stored_kwh(), dt_h)
        # np.where(plugged, 0.0, drive): drive is finite and >= +0.0, so times 0.0 it is +0.0.
        return drive if self._n_plugged == 0 else np.multiply(drive, self._absent, out=drive)

    def _drive_energy(self, k: np.ndarray, stored: np.ndarray, dt_h: float) -> np.ndarray:
        """What packs with ``k`` storing ``stored`` kWh would use on the road in ``dt_h``
        hours, down to ``soc_floor`` at most."""
        room = np.subtract(stored, k * self._floor_integral)
        np.maximum(room, _ZERO, out=room)
        return np.minimum(self.cfg.driving_kw * dt_h, room, out=room)

    def summary(self) -> dict[str, float]:
        """Day totals (battery side): V2G energy out and in, driving, SOC and SOH."""
        out, into, drive = self._hourly_energy()
        return {
            "energy_discharged_kwh": round(_total(out), 6),
            "energy_charged_kwh": round(_total(into), 6),
            "driving_energy_kwh": round(_total(drive), 6),
            "overnight_charge_kwh": round(float(_add(self.overnight_kwh, None)), 6),
            "start_mean_soc": round(_mean(self.soc_start), 6),
            "end_mean_soc": round(_mean(self.soc), 6),
            "soh_loss": _mean(self.soh_start - self.soh),
            "end_mean_soh": round(_mean(self.soh), 8),
            "evs": int(self.soc.size),
        }


class _Unasked(Dispatch):
    """What :meth:`FleetSupply.limit` gives for a request of nothing: ``commit`` knows from
    the type that no battery power is asked for (its arrays are never changed)."""


class _Hour(NamedTuple):
    """What one committed hour leaves for the results (references: arrays are never
    changed in place after the commit)."""

    dispatch: Dispatch
    p_hub: np.ndarray
    e_v2g: np.ndarray | None
    e_drive: np.ndarray | None
    soc: np.ndarray
    soh: np.ndarray
    plugged: np.ndarray
    plugged_in: np.ndarray
    capability: _Capability


class _Capability:
    """One hour's power capability of the EVs, from the state at the start of the hour
    (references: the fleet replaces its state arrays, never changes them in place), with
    ``cap`` (``[discharge, charge]`` per EV, kW) and ``avail`` (its per-hub sums) filled in
    when first needed (:meth:`FleetSupply._capability`)."""

    __slots__ = ("avail", "cap", "dt_h", "n_plugged", "plugged", "soc", "soh")

    def __init__(
        self, soc: np.ndarray, soh: np.ndarray, plugged: np.ndarray, n_plugged: int, dt_h: float
    ) -> None:
        self.soc = soc
        self.soh = soh
        self.plugged = plugged
        self.n_plugged = n_plugged
        self.dt_h = dt_h
        self.cap: np.ndarray | None = None
        self.avail: np.ndarray | None = None


#: The most hours whose capability :meth:`FleetSupply.hourly_columns` computes in one go: the
#: stacked arrays of more hours fall out of the cache and cost more per hour than one alone.
CAPABILITY_HOURS = 9

#: The keys of :meth:`FleetSupply.hourly_columns`, in the order of the results.
HOURLY_COLUMNS = (
    "rho",
    "ev_plugged",
    "fleet_mean_soc",
    "plugged_mean_soc",
    "p_avail_kw",
    "p_charge_avail_kw",
    "p_sup_kw",
    "q_sup_kvar",
    "p_battery_kw",
    "energy_out_kwh",
    "energy_in_kwh",
    "driving_kwh",
    "soh_loss",
    "fleet_mean_soh",
)


def _stacked(hours: list[np.ndarray | None], zero: np.ndarray) -> np.ndarray:
    """The hours' per-EV arrays stacked, ``None`` (nothing moved) as ``zero`` (one hour's)."""
    if not hours:
        return np.zeros((0, *zero.shape))
    return np.array([zero if x is None else x for x in hours])


def _hub_sums(hours: list[np.ndarray | None], shape: tuple[int, int]) -> np.ndarray:
    """Each hour's per-EV array of ``shape`` summed per hub, ``None`` (nothing moved) as
    +0.0: ``_add(_stacked(hours, zeros), 2)`` (numpy sums each EV row as it sums the
    stack's) without stacking the day."""
    sums = np.zeros((len(hours), shape[0]))
    for hour, x in enumerate(hours):
        if x is not None:
            _add(x, 1, out=sums[hour])
    return sums


def _masked_mean(x: np.ndarray, mask: np.ndarray, n: np.ndarray) -> np.ndarray:
    total = _add(x * mask, -1)
    if n.all():  # every hub has EVs plugged in: no 0 / 0 to skip
        return total / n
    # nan where nobody is plugged in; dividing only where n > 0 needs no np.errstate.
    return np.divide(total, n, out=np.full(total.shape, np.nan), where=n > 0)


def _mean(x: np.ndarray) -> float:
    """``float(x.mean())`` (numpy's mean is this sum over this count) without its overhead."""
    return float(_add(x, None) / x.size)


def _total(per_hour_hub: np.ndarray) -> float:
    """``float(x.sum(axis=0).sum())``, the hubs' day totals summed, without the Python layer
    of ``ndarray.sum`` (which is this reduction)."""
    return float(_add(_add(per_hour_hub, 0), None))
