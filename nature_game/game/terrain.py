"""Nature's terrain catalogue: the concrete changes it may make to a region (docs/game.md).

With terrain control on, nature picks one entry of this catalogue each time
the driver is about to enter a region, and the region's navigability becomes
the road *as given* with that change applied. The catalogue of a road with
regions of ``region_length`` rows and ``lanes`` lanes is, in order:

=====================  ===================================================
index                  change
=====================  ===================================================
``0``                  ``as_given``: the region as the road draws it
``1 + r*lanes + l``    ``pothole(r, l)``: the cell at row ``r`` of the region
                       (counted from the region's first row) and lane ``l``
                       becomes unpaved; on an unpaved cell it changes nothing
``1 + rows*lanes``     ``narrowing``: in each row, the outermost paved cell
                       becomes unpaved
=====================  ===================================================

*Outermost* means farthest from the road's centre line (lane ``(lanes-1)/2``);
where two paved cells are equally far, the left one (lower lane number) goes.
A row with no paved cell is left as it is.

The changes are deterministic; nature's randomness lives in its terrain
strategies (:mod:`nature_game.policies.nature`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from nature_game.base.errors import ParameterError
from nature_game.game.road import PAVED_THRESHOLD, Road

__all__ = ["AS_GIVEN", "TerrainCatalogue"]

#: Index of the "as given" entry, the no-change action.
AS_GIVEN = 0


@dataclass(frozen=True)
class TerrainCatalogue:
    """The terrain changes for regions of ``region_length`` rows by ``lanes`` lanes."""

    region_length: int
    lanes: int
    names: tuple[str, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = ["as_given"]
        names += [
            f"pothole({r}, {l})"
            for r in range(self.region_length)
            for l in range(self.lanes)  # noqa: E741 - l is the lane, as in docs/game.md's pothole(r, l)
        ]
        names.append("narrowing")
        object.__setattr__(self, "names", tuple(names))

    def __len__(self) -> int:
        return len(self.names)

    @property
    def narrowing(self) -> int:
        """Index of the narrowing entry."""
        return len(self.names) - 1

    def pothole(self, row: int, lane: int) -> int:
        """Index of the pothole at ``(row, lane)`` of a region."""
        if not (0 <= row < self.region_length and 0 <= lane < self.lanes):
            raise IndexError(
                f"pothole ({row}, {lane}) is off a region of {self.region_length} "
                f"rows x {self.lanes} lanes"
            )
        return 1 + row * self.lanes + lane

    def apply(self, region: np.ndarray, entry: int) -> np.ndarray:
        """The navigability of ``region`` (shape ``(region_length, lanes)``) after ``entry``."""
        if not 0 <= entry < len(self):
            raise IndexError(f"terrain entry {entry} is not in 0..{len(self) - 1}")
        out = np.array(region, dtype=np.float64)
        if entry == AS_GIVEN:
            return out
        if entry == self.narrowing:
            centre = (self.lanes - 1) / 2
            # farther from the centre first; on a tie the lower lane first
            order = sorted(range(self.lanes), key=lambda lane: (-abs(lane - centre), lane))
            for row in out:
                for lane in order:
                    if row[lane] >= PAVED_THRESHOLD:
                        row[lane] = 0.0
                        break
            return out
        row, lane = divmod(entry - 1, self.lanes)
        if out[row, lane] >= PAVED_THRESHOLD:
            out[row, lane] = 0.0
        return out

    def table(self, road: Road) -> np.ndarray:
        """Every region of ``road`` under every entry.

        Returns:
            float array of shape ``(n_regions, len(self), region_length, lanes)``.
        """
        if (road.region_length, road.lanes) != (self.region_length, self.lanes):
            raise ParameterError(
                f"this catalogue is for regions of {self.region_length} rows x "
                f"{self.lanes} lanes, not {road.region_length} x {road.lanes}"
            )
        return np.stack(
            [
                np.stack([self.apply(region.navigability, e) for e in range(len(self))])
                for region in road.regions()
            ]
        )
