"""A marginal point of a critical search or of a followed marginal curve (paper section 5.1): the flow where a
mode crosses Re sigma = 0, its kind and the evidence for it."""
from __future__ import annotations

import dataclasses
import math

MARGIN_KINDS = ("propagating", "stationary", "continuum")   # a margin's kind, flagged 0, 1, 2 in sweep files
STATIONARY = 1e-6                      # |Im sigma| below which a marginal mode is stationary
SAME_MODE = 0.1                        # a mode within this of sigma (relative to max(|sigma|, 0.05)) is sigma's
                                       # beside a margin or a jump


def same_mode(other: complex, sigma: complex) -> bool:
    """Whether the eigenvalue `other` is within SAME_MODE max(|sigma|, 0.05) of sigma: sigma's mode at a nearby
    flow."""
    return abs(other - sigma) <= SAME_MODE * max(abs(sigma), 0.05)


@dataclasses.dataclass(frozen=True)
class Margin:
    """A marginal point: the flow (nubar, theta_deg, nu_wall) where the mode of k_c, sigma (Re sigma ~ 0),
    crosses Re sigma = 0; kind one of MARGIN_KINDS; the evidence where known: the side of the stable flows
    ("below" or "above" nubar), Re sigma of the mode on either side (fresh spectra at nubar -+ REPRODUCE_STEP,
    or the followed points) and `through`, the points of a mode followed through a jump of G (jump.followed)."""

    nubar: float
    theta_deg: float
    nu_wall: float
    k_c: float
    sigma: complex
    kind: str
    stable_side: str | None = None
    growth_below: float | None = None
    growth_above: float | None = None
    through: tuple = ()

    @classmethod
    def of(cls, nubar, flow, k, sigma, kind: str | None = None, **evidence) -> Margin:
        """The margin of the mode sigma at k of `flow`; kind (default): stationary below STATIONARY |Im sigma|,
        else propagating."""
        kind = kind or ("stationary" if abs(sigma.imag) < STATIONARY else "propagating")
        return cls(nubar, flow.theta_deg, flow.nu_wall, k, complex(sigma), kind, **evidence)

    @property
    def lambda_c(self) -> float:
        return 2 * math.pi / self.k_c

    @property
    def sigma_im(self) -> float:
        return abs(self.sigma.imag)

    def summary(self) -> dict:
        """Plain values (JSON): nubar, theta_deg, nu_wall, k_c, lambda_c, sigma_im, kind, and the evidence known
        (stable_side, growth_below, growth_above, through)."""
        out = {"nubar": self.nubar, "theta_deg": self.theta_deg, "nu_wall": self.nu_wall, "k_c": self.k_c,
               "lambda_c": self.lambda_c, "sigma_im": self.sigma_im, "kind": self.kind}
        for name in ("stable_side", "growth_below", "growth_above"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        if self.through:
            out["through"] = list(self.through)
        return out
