"""The goal space: a box of normalised goals, split into named groups."""

from __future__ import annotations

import operator
from collections.abc import Iterable, Mapping, Sequence

import torch
from torch import Tensor

from deimos.goals.checks import nonfinite_rows

__all__ = ["GoalSpace"]


def _as_vector(value: Sequence[float] | Tensor, what: str) -> Tensor:
    """Turn ``value`` into a 1-D float64 tensor or raise a ``ValueError`` naming ``what``."""
    try:
        raw = torch.as_tensor(value, dtype=torch.float64).detach().cpu()
    except (TypeError, ValueError, RuntimeError) as exc:
        raise ValueError(f"GoalSpace: {what}={value!r} is not a sequence of numbers") from exc
    if raw.ndim > 1:
        raise ValueError(f"GoalSpace: {what} has shape {tuple(raw.shape)}; bounds are one number "
                         "per goal dimension (a 1-D sequence)")
    vec = raw.flatten()
    if vec.numel() == 0:
        raise ValueError(f"GoalSpace: {what} is empty; a goal space needs at least one dimension")
    bad = (~torch.isfinite(vec)).nonzero().flatten().tolist()
    if bad:
        raise ValueError(f"GoalSpace: {what} has non-finite entries at indices {bad}: {value!r}")
    return vec


def _integer_indices(idx: object) -> list[int] | None:
    """``idx`` as a list of ints, or ``None`` if it is not a sequence of integers (no bools)."""
    if isinstance(idx, str | bytes | Mapping) or not isinstance(idx, Iterable):
        return None
    out = []
    for i in idx:
        if isinstance(i, bool):
            return None
        try:
            out.append(operator.index(i))  # int, numpy integer, integer 0-d tensor
        except TypeError:
            return None
    return out


class GoalSpace:
    """A box ``[low, high]`` of normalised goals (the paper's ``[-1, 1]^G``), split into groups.

    Samplers only ever see goals in this box; a task maps them to physical commands (m/s, rad/s,
    metres). Groups name sets of goal dimensions that are judged together, e.g. a quadruped's
    ``"base"`` velocities and its ``"arm"`` target: the curriculum baseline widens each group on
    its own and goal-matching rewards are reported per group.

    Args:
        low: Lower bound of each goal dimension.
        high: Upper bound of each goal dimension; must be strictly greater than ``low``.
        names: Optional name per dimension (unique); defaults to ``"g0", "g1", ...``.
        groups: Optional mapping from group name to the dimension indices it holds. Groups must be
            disjoint and together cover every dimension. Defaults to one group ``"all"``.

    Raises:
        ValueError: On non-finite bounds, ``low >= high``, unequal lengths, bad names or groups.

    """

    def __init__(
        self,
        low: Sequence[float] | Tensor,
        high: Sequence[float] | Tensor,
        names: Sequence[str] | None = None,
        groups: Mapping[str, Sequence[int]] | None = None,
    ) -> None:
        low_v = _as_vector(low, "low")
        high_v = _as_vector(high, "high")
        if low_v.numel() != high_v.numel():
            raise ValueError(
                f"GoalSpace: low has {low_v.numel()} entries but high has {high_v.numel()}"
            )
        # Checked after the cast to float32, the bounds' working precision: [1, 1 + 1e-12]
        # would become an empty box.
        low32, high32 = low_v.to(torch.float32), high_v.to(torch.float32)
        bad = (low32 >= high32).nonzero().flatten().tolist()
        if bad:
            pairs = ", ".join(f"{i}: [{low_v[i].item()}, {high_v[i].item()}]" for i in bad)
            raise ValueError("GoalSpace: need low < high in every dimension (in float32); "
                             f"violated at {pairs}")
        dim = low_v.numel()
        self._low = low_v.to(torch.float32)
        self._high = high_v.to(torch.float32)
        self._names = self._check_names(names, dim)
        self._groups = self._check_groups(groups, dim)
        self._is_unit = bool((self._low == -1).all() and (self._high == 1).all())
        # Centre and half-width from the bounds as given (float64), rounded once: the affine
        # map to and from [-1, 1] is then exactly ``u * half + centre`` in the working dtype.
        self._low64, self._high64 = low_v, high_v
        self._centre64, self._half64 = (low_v + high_v) / 2, (high_v - low_v) / 2
        self._cache: dict[tuple[torch.device, torch.dtype], tuple[Tensor, Tensor]] = {}
        self._affine: dict[tuple[torch.device, torch.dtype], tuple[Tensor, Tensor]] = {}

    @staticmethod
    def _check_names(names: Sequence[str] | None, dim: int) -> tuple[str, ...]:
        if names is None:
            return tuple(f"g{i}" for i in range(dim))
        names_t = tuple(names)
        if isinstance(names, str) or len(names_t) != dim:
            raise ValueError(f"GoalSpace: names={names!r} must hold exactly {dim} strings")
        if len(set(names_t)) != dim:
            raise ValueError(f"GoalSpace: names={names!r} must be unique")
        return tuple(str(n) for n in names_t)

    @staticmethod
    def _check_groups(
        groups: Mapping[str, Sequence[int]] | None, dim: int
    ) -> dict[str, list[int]]:
        if groups is None:
            return {"all": list(range(dim))}
        if not isinstance(groups, Mapping) or len(groups) == 0:
            raise ValueError(
                f"GoalSpace: groups={groups!r} must be a non-empty name -> indices map")
        seen: dict[int, str] = {}
        out: dict[str, list[int]] = {}
        if len({str(n) for n in groups}) != len(groups):
            raise ValueError(f"GoalSpace: group names {list(groups)} collide as strings")
        for name, idx in groups.items():
            indices = _integer_indices(idx)
            if indices is None:
                raise ValueError(
                    f"GoalSpace: group {name!r} must list integer indices, got {idx!r}")
            if not indices:
                raise ValueError(f"GoalSpace: group {name!r} is empty")
            if len(set(indices)) != len(indices):
                raise ValueError(f"GoalSpace: group {name!r} repeats an index: {indices}")
            for i in indices:
                if not 0 <= i < dim:
                    raise ValueError(
                        f"GoalSpace: group {name!r} holds index {i}, outside [0, {dim - 1}]"
                    )
                if i in seen:
                    raise ValueError(
                        f"GoalSpace: index {i} is in both group {seen[i]!r} and group {name!r}; "
                        "groups must be disjoint"
                    )
                seen[i] = name
            out[str(name)] = indices
        missing = sorted(set(range(dim)) - set(seen))
        if missing:
            raise ValueError(f"GoalSpace: indices {missing} belong to no group; groups must cover")
        return out

    @classmethod
    def symmetric(
        cls,
        dim: int,
        names: Sequence[str] | None = None,
        groups: Mapping[str, Sequence[int]] | None = None,
    ) -> GoalSpace:
        """The paper's box ``[-1, 1]^dim``."""
        if dim < 1:
            raise ValueError(f"GoalSpace: dim={dim} must be >= 1")
        return cls([-1.0] * dim, [1.0] * dim, names=names, groups=groups)

    # ------------------------------------------------------------------ properties
    @property
    def dim(self) -> int:
        """Number of goal dimensions ``G``."""
        return self._low.numel()

    @property
    def low(self) -> Tensor:
        """Lower bounds, shape ``(G,)``, float32 (a copy)."""
        return self._low.clone()

    @property
    def high(self) -> Tensor:
        """Upper bounds, shape ``(G,)``, float32 (a copy)."""
        return self._high.clone()

    @property
    def centre(self) -> Tensor:
        """Centre of the box, shape ``(G,)``."""
        return (self._low + self._high) / 2

    @property
    def names(self) -> tuple[str, ...]:
        """Name of each dimension."""
        return self._names

    @property
    def groups(self) -> dict[str, list[int]]:
        """Group name -> dimension indices, in declaration order (a copy)."""
        return {k: list(v) for k, v in self._groups.items()}

    @property
    def group_names(self) -> tuple[str, ...]:
        """Group names in declaration order; column order of per-group tensors."""
        return tuple(self._groups)

    @property
    def n_groups(self) -> int:
        """Number of groups."""
        return len(self._groups)

    # ------------------------------------------------------------------ operations
    def _bounds(self, like: Tensor) -> tuple[Tensor, Tensor]:
        """``(low, high)`` on ``like``'s device and dtype, cached (they sit on hot paths)."""
        key = (like.device, like.dtype)
        if key not in self._cache:
            self._cache[key] = (self._low.to(like.device, like.dtype),
                                self._high.to(like.device, like.dtype))
        return self._cache[key]

    def sample_uniform(
        self,
        n: int | Sequence[int],
        generator: torch.Generator | None = None,
        device: torch.device | str | None = None,
    ) -> Tensor:
        """Draw goals uniformly from the box.

        Args:
            n: Number of goals, or a leading shape such as ``(B, N)``.
            generator: Optional torch generator, for reproducible draws.
            device: Device of the result; defaults to the generator's device, else CPU.

        Returns:
            A float32 tensor of shape ``(*n, G)``.

        """
        shape = (int(n),) if isinstance(n, int) else tuple(int(k) for k in n)
        if any(k < 0 for k in shape):
            raise ValueError(f"GoalSpace.sample_uniform: n={n!r} must be non-negative")
        if device is None:
            device = generator.device if generator is not None else "cpu"
        u = torch.rand((*shape, self.dim), generator=generator, device=device)
        low, high = self._bounds(u)
        return low + u * (high - low)

    def contains(self, x: Tensor) -> Tensor:
        """Whether each goal lies in the (closed) box: ``(..., G) -> (...)`` bool."""
        x = self.check(x, "x")
        low, high = self._bounds(x)
        return ((x >= low) & (x <= high)).all(dim=-1)

    def clip(self, x: Tensor) -> Tensor:
        """Project goals onto the box, shape kept."""
        x = self.check(x, "x")
        low, high = self._bounds(x)
        return torch.clamp(x, low, high)

    def to_unit(self, x: Tensor) -> Tensor:
        """Map goals affinely from the box to ``[-1, 1]^G``.

        For the paper's box this is the identity and returns ``x`` itself, not a copy.
        """
        if self._is_unit:
            return x
        centre, half = self._centre_half(x)
        return (x - centre) / half

    def from_unit(self, u: Tensor) -> Tensor:
        """Inverse of :meth:`to_unit` (also returns ``u`` itself for the paper's box)."""
        if self._is_unit:
            return u
        centre, half = self._centre_half(u)
        return u * half + centre

    def _centre_half(self, like: Tensor) -> tuple[Tensor, Tensor]:
        """``(centre, half-width)`` on ``like``'s device and dtype, cached."""
        key = (like.device, like.dtype)
        if key not in self._affine:
            self._affine[key] = (self._centre64.to(like.device, like.dtype),
                                 self._half64.to(like.device, like.dtype))
        return self._affine[key]

    def check(self, x: Tensor, what: str = "goals",
              batch_shape: tuple[int, ...] | None = None) -> Tensor:
        """Validate a goal tensor: last dimension ``G``, finite, optional leading shape.

        Returns ``x`` as a float32 tensor; raises ``ValueError`` naming ``what`` otherwise.
        """
        if not isinstance(x, Tensor):
            raise ValueError(f"{what} must be a torch.Tensor, got {type(x).__name__}")
        if x.ndim == 0 or x.shape[-1] != self.dim:
            raise ValueError(f"{what} has shape {tuple(x.shape)}; expected (..., {self.dim})")
        if batch_shape is not None and tuple(x.shape[:-1]) != tuple(batch_shape):
            raise ValueError(
                f"{what} has shape {tuple(x.shape)}; expected {(*batch_shape, self.dim)}"
            )
        x = x.float()
        bad = nonfinite_rows(x.reshape(-1, self.dim))
        if bad:
            raise ValueError(f"{what} has non-finite values in rows {bad[:20]}")
        return x

    def check_inside(self, x: Tensor, what: str = "goals") -> None:
        """Raise ``ValueError`` naming ``what`` and its rows unless ``x`` (..., G) is in the box.

        The bounds are the float32 ones, inclusive.
        """
        low, high = self._bounds(x)
        flat = x.reshape(-1, self.dim)
        outside = ((flat < low) | (flat > high)).any(dim=1).nonzero().flatten().tolist()
        if outside:
            row = flat[outside[0]].tolist()
            raise ValueError(f"{what} lie outside the goal space [{self._low.tolist()}, "
                             f"{self._high.tolist()}] in rows {outside[:20]} (row "
                             f"{outside[0]}: {row})")

    # ------------------------------------------------------------------ (de)serialisation
    def to_dict(self) -> dict[str, object]:
        """A JSON-friendly description; :meth:`from_dict` rebuilds the same space."""
        return {
            "low": self._low64.tolist(),
            "high": self._high64.tolist(),
            "names": list(self._names),
            "groups": self.groups,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> GoalSpace:
        """Rebuild a space written by :meth:`to_dict`."""
        return cls(d["low"], d["high"], names=d.get("names"), groups=d.get("groups"))  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GoalSpace):
            return NotImplemented
        return (
            torch.equal(self._low64, other._low64)
            and torch.equal(self._high64, other._high64)
            and self._names == other._names
            and self._groups == other._groups
        )

    def __hash__(self) -> int:
        return hash((tuple(self._low64.tolist()), tuple(self._high64.tolist()), self._names))

    def __repr__(self) -> str:
        lo = [round(v, 4) for v in self._low.tolist()]
        hi = [round(v, 4) for v in self._high.tolist()]
        return f"GoalSpace(low={lo}, high={hi}, names={list(self._names)}, groups={self._groups})"
