"""The answer of :func:`chatterlab.why.why`: the limiting mode, its energy split, and (when computed) the sensitivities.

:class:`WhyResult` holds the parts; ``to_dict()`` is its JSON form, ``format()`` the table the
command prints, ``figures()`` / ``plot(folder)`` the figures (mode shape at the model's points,
energy bar chart, and the sensitivity tornado when the result carries sensitivities).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chatterlab.why.energy import TOOL_AMPLITUDE_M, EnergySplit, Quantity
from chatterlab.why.limiting_mode import LimitingMode

__all__ = ["WhyResult"]

FIGURE_NAMES = ("mode_shape.png", "energy.png")  # and "sensitivity.png" with sensitivities


@dataclass(frozen=True, eq=False)
class WhyResult:
    """Which mode and which elements limit the cut (:func:`chatterlab.why.why`).

    Attributes
    ----------
    source : str
        What was analysed (model file, ``"cross_slide"``, ``"<Structure>"`` …).
    point : str or None
        The tool point.
    c0 : float
        Cutting force constant C0 used, N/m².
    system : str
        ``"structure"`` or ``"structure + drives U, W"`` …: what G_y was computed on.
    limiting : LimitingMode
        Chatter frequency, the modes' shares of ``Re G_y`` and their shapes.
    energy : EnergySplit or None
        Energies of the chatter vibration per element or per DOF (None for a bare state space).
    energy_note : str
        Why :attr:`energy` is absent, or what it is over.
    sensitivity : object or None
        The exact sensitivities of b_lim (:mod:`chatterlab.why.sensitivity`), when computed: any
        object with ``to_dict()``, ``format(top)`` and ``plot(ax)``.
    method : str or None
        ``"zoa"`` for a milling cut (its ZOA limit, :mod:`chatterlab.why.milling`; ``c0`` holds K_t,
        ``b_lim`` the axial depth a_lim, ``G_y`` stands for −μ); None for turning.
    cut_text : str
        How the model line names the cut (default: ``C0 = …``).
    """

    source: str
    point: str | None
    c0: float
    system: str
    limiting: LimitingMode
    energy: EnergySplit | None
    energy_note: str
    sensitivity: object | None = None
    method: str | None = None
    cut_text: str = ""

    def __repr__(self) -> str:
        lm = self.limiting
        k = lm.index
        return (
            f"WhyResult({self.source!r}: b_lim {1e3 * lm.b_lim_m:.4g} mm at {lm.chatter_freq_hz:.1f} Hz, "
            f"mode {lm.freq_hz[k]:.1f} Hz share {100 * lm.shares[k]:.1f} %, energy {self.energy!r})"
        )

    def to_dict(self) -> dict:
        """Plain-Python form (JSON-ready): ``model``, ``limiting``, ``energy``, ``energy_by_group``, ``sensitivity``."""
        sensitivity = getattr(self.sensitivity, "to_dict", None)
        return {
            "model": {"source": self.source, "point": self.point, "c0_n_per_m2": self.c0, "system": self.system},
            "limiting": self.limiting.to_dict(),
            "energy": None if self.energy is None else self.energy.to_dict(),
            "energy_by_group": None if self.energy is None else self.energy.grouped().to_dict(),
            "energy_note": self.energy_note,
            "sensitivity": None if sensitivity is None else sensitivity(),
        } | ({} if self.method is None else {"method": self.method})

    def format(self, top: int = 5) -> str:
        """The table ``chatterlab why`` prints: the limit, the dominant modes, the top elements.

        Parameters
        ----------
        top : int
            Number of elements listed by strain energy and by dissipation.
        """
        lm = self.limiting
        milling = self.method == "zoa"
        limit, lobe = ("a_lim", "k") if milling else ("b_lim", "N")
        where = f"{limit},min" if lm.speed_rpm is None else f"{limit} at {lm.speed_rpm:g} rpm (lobe {lobe} = {lm.lobe})"
        value = f"Re μ = {-lm.gy.real:.4g} 1/m ({self.method})" if milling else f"Re G_y = {lm.gy.real:.4g} m/N"
        lines = [
            f"model: {self.source} ({self.system}), tool point {self.point!r}, "
            + (self.cut_text or f"C0 = {self.c0:.4g} N/m²"),
            f"{where} = {1e3 * lm.b_lim_m:.3f} mm, chatter at {lm.chatter_freq_hz:.1f} Hz, {value}",
            "",
            f"dominant modes (share of {'Re μ' if milling else 'Re G_y'} at the chatter frequency; "
            "the shares sum to 100 %):",
            f"{'mode':>5}  {'f_n [Hz]':>10}  {'zeta [%]':>8}  {'share [%]':>9}",
        ]
        for k in lm.dominant:
            lines.append(f"{k + 1:>5}  {lm.freq_hz[k]:>10.2f}  {100 * lm.zeta[k]:>8.3f}  {100 * lm.shares[k]:>9.1f}")
        rest = 1.0 - float(np.sum(lm.shares[lm.dominant]))
        lines.append(f"{'rest':>5}  {'':>10}  {'':>8}  {100 * rest:>9.1f}")
        lines.append("")
        if self.energy is None:
            lines.append(f"energy: {self.energy_note}")
        else:
            groups = self.energy.grouped()
            what = "the limiting mode" if groups.vibration == "mode" else "the forced chatter vibration"
            along = "under the force along v" if milling else "along n"
            lines.append(
                f"energy of {what} at {groups.freq_hz:.1f} Hz ({TOOL_AMPLITUDE_M * 1e6:g} µm at the tool {along}), "
                f"{groups.note}:"
            )
            tables: tuple[tuple[Quantity, str], ...] = (
                ("strain", "strain energy"),
                ("dissipation", "dissipation per cycle"),
            )
            for quantity, label in tables:
                share = groups.share(quantity)
                lines.append(f"  top by {label}:")
                for i in groups.top(quantity, top):
                    lines.append(f"    {groups.names[i]:<28s} {groups.kinds[i]:<28.28s} {100 * share[i]:>6.1f} %")
        sensitivity = getattr(self.sensitivity, "format", None)
        if sensitivity is not None:
            lines += ["", sensitivity(top)]
        return "\n".join(lines)

    def figures(self) -> dict:
        """The figures by file name: ``mode_shape.png``, ``energy.png`` (and ``sensitivity.png``)."""
        import matplotlib.pyplot as plt

        out = {}
        fig, (points, dofs) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [1, 3]})
        self.plot_mode_shape(points)
        self.plot_mode_dofs(dofs)
        out[FIGURE_NAMES[0]] = fig
        if self.energy is not None:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            self.plot_energy(ax)
            out[FIGURE_NAMES[1]] = fig
        plot = getattr(self.sensitivity, "plot", None)
        if plot is not None:
            fig, ax = plt.subplots(figsize=(8, 5))
            plot(ax)
            out["sensitivity.png"] = fig
        for fig in out.values():
            fig.tight_layout()
        return out

    def plot(self, folder) -> list[Path]:
        """Write :meth:`figures` into ``folder`` (created if missing); returns the files written.

        Parameters
        ----------
        folder : str or Path
            Output folder.
        """
        import matplotlib.pyplot as plt

        target = Path(folder)
        target.mkdir(parents=True, exist_ok=True)
        written = []
        for name, fig in self.figures().items():
            fig.savefig(target / name, dpi=150)
            plt.close(fig)
            written.append(target / name)
        return written

    def plot_mode_shape(self, ax=None):
        """The limiting mode's displacement at every point and direction (per unit tool motion along n).

        Bars: amplitude; the phase relative to the tool is in the label.  Returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        lm = self.limiting
        k = lm.index
        if lm.point_shapes:
            labels = [f"{p}.{d}" for p, dirs in lm.point_directions.items() for d in dirs]
            values = np.concatenate([shape[:, k] for shape in lm.point_shapes.values()])
        else:
            labels, values = list(lm.coordinates), lm.shapes[:, k]
        ax.bar(range(len(values)), np.abs(values), color=np.where(np.cos(np.angle(values)) >= 0, "C0", "C3"))
        ax.set_xticks(range(len(values)), labels, rotation=60, ha="right", fontsize=7)
        milling = self.method == "zoa"
        ax.set_ylabel(f"|displacement| per unit tool motion along {'G v' if milling else 'n'}", fontsize=8)
        ax.set_title(
            f"mode {lm.freq_hz[k]:.1f} Hz, ζ {100 * lm.zeta[k]:.2f} %, {100 * lm.shares[k]:.0f} % of "
            f"{'Re μ' if milling else 'Re G_y'}: "
            "at the points\n(blue: in phase with the tool, red: opposite)",
            fontsize=8,
        )
        ax.grid(True, axis="y", alpha=0.3)
        return ax

    def plot_mode_dofs(self, ax=None, *, top: int = 20):
        """The limiting mode's largest DOF amplitudes (per unit tool motion along n); returns the axes.

        Translations in m/m, rotations in rad/m, colours as :meth:`plot_mode_shape`.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        top : int
            Number of DOFs shown (the largest amplitudes).
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        lm = self.limiting
        shape = lm.shapes[:, lm.index]
        chosen = np.argsort(-np.abs(shape), kind="stable")[:top]
        ax.bar(
            range(chosen.size), np.abs(shape[chosen]), color=np.where(np.cos(np.angle(shape[chosen])) >= 0, "C0", "C3")
        )
        ax.set_xticks(range(chosen.size), [lm.coordinates[i] for i in chosen], rotation=60, ha="right", fontsize=7)
        ax.set_ylabel("|DOF amplitude| (m/m, rad/m)", fontsize=8)
        ax.set_title(f"its {chosen.size} largest of {shape.size} coordinates", fontsize=8)
        ax.grid(True, axis="y", alpha=0.3)
        return ax

    def plot_energy(self, ax=None, *, top: int = 12):
        """Bar chart of the largest groups' shares of strain energy and dissipation; returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        top : int
            Number of groups shown (the largest by strain energy or dissipation).
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        if self.energy is None:
            ax.text(0.5, 0.5, self.energy_note, ha="center", va="center", transform=ax.transAxes, wrap=True)
            return ax
        groups = self.energy.grouped()
        strain, dissipation = groups.share("strain"), groups.share("dissipation")
        chosen = list(dict.fromkeys(groups.top("strain", top) + groups.top("dissipation", top)))[:top]
        chosen.sort(key=lambda i: -max(strain[i], dissipation[i]))
        y = np.arange(len(chosen))
        ax.barh(y - 0.2, 100 * strain[chosen], height=0.4, label="strain energy")
        ax.barh(y + 0.2, 100 * dissipation[chosen], height=0.4, label="dissipation per cycle")
        ax.set_yticks(y, [groups.names[i] for i in chosen], fontsize=8)
        ax.invert_yaxis()
        ax.set_xlabel("share of the total [%]")
        ax.set_title(f"energy of the chatter vibration at {groups.freq_hz:.1f} Hz", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        return ax
