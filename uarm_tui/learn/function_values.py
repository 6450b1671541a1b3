"""Values that are a function of the features, not a table: linear-q's and dqn's.

Why it is built so: docs/architecture.md, "Module notes", ``learn/function_values.py``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np

from uarm_tui.errors import UarmError, install_hint
from uarm_tui.learn.network_config import MAX_PARAMETERS, NetworkConfig
from uarm_tui.learn.values import ValuesKind, choice_values
from uarm_tui.sim.interface import FEATURE_NAMES

N_FEATURES = len(FEATURE_NAMES)
LINEAR, DQN = "linear", "dqn"
INSTALL_HINT = f"--agent dqn needs PyTorch (torch==2.13.0, the CPU build): {install_hint('deep')}"
# What the fork server of a network's actors imports before it forks them: torch, and torch._dynamo,
# which a network's first optimiser step imports (torch.optim's add_param_group is wrapped by it):
# about 900 modules, 1.2 s of CPU in every actor process otherwise.
TORCH_PRELOAD_MODULES = ("uarm_tui.learn.function_values", "torch", "torch._dynamo")


def as_features(obs: Any, n_features: int) -> np.ndarray:
    """The observation as a float64 feature vector."""
    x = np.asarray(obs, dtype=np.float64)
    if x.shape != (n_features,):
        raise TypeError(f"expected a feature vector of length {n_features}, got {obs!r}")
    return x


def _fields(values: "_FunctionValues", layers: tuple[int, ...]) -> dict[str, Any]:
    return {
        "n_states": values.n_states, "n_actions": values.n_actions, "features": list(FEATURE_NAMES),
        "layers": list(layers), "learnt_from": values.learnt_from,
    }


def _learnt_from(manifest: Mapping[str, Any], n_states: int) -> int:
    k = manifest.get("learnt_from", 0)
    if type(k) is not int or not 0 <= k <= n_states:
        raise ValueError(f"manifest: learnt_from must be a whole number of states in [0, {n_states}]")
    return k


class _FunctionValues:
    """What both kinds share: the scene's sizes, the learnt-from count, greedy ties."""

    kind = ""
    publishes_changes = False  # every publication is the whole function

    def __init__(self, n_states: int, n_actions: int) -> None:
        self.n_states = int(n_states)
        self._n_actions = int(n_actions)
        self.learnt_from = 0  # distinct states learnt from (the learner keeps it)
        self.blocked: Callable[[Any], np.ndarray] | None = None  # skip_blocked: set by the learner from its env

    @property
    def n_actions(self) -> int:
        return self._n_actions

    def __len__(self) -> int:
        return self.learnt_from

    def action_values(self, obs: Any) -> np.ndarray:
        raise NotImplementedError

    def greedy_action(self, obs: Any) -> int:
        return int(np.argmax(choice_values(self, obs)))  # ties to the lowest action (of those not blocked)

    def has_values(self, obs: Any) -> bool:
        return True


class LinearValues(_FunctionValues):
    """``Q(s, a) = weights[a] . x(s) + bias[a]``."""

    kind = LINEAR

    def __init__(self, n_states: int, n_actions: int, q_init: float = 0.0) -> None:
        super().__init__(n_states, n_actions)
        self.weights = np.zeros((self.n_actions, N_FEATURES), dtype=np.float64)
        self.bias = np.full(self.n_actions, float(q_init), dtype=np.float64)

    def action_values(self, obs: Any) -> np.ndarray:
        return self.weights @ as_features(obs, N_FEATURES) + self.bias

    def copy(self) -> "LinearValues":
        other = LinearValues(self.n_states, self.n_actions)
        other.weights, other.bias, other.learnt_from = self.weights.copy(), self.bias.copy(), self.learnt_from
        other.blocked = self.blocked
        return other

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"weights": self.weights.copy(), "bias": self.bias.copy()}

    def published(self, changed: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Every weight: a linear function changes everywhere at every step."""
        return self.weights.copy(), self.bias.copy()

    def receive(self, payload: tuple[np.ndarray, np.ndarray]) -> None:
        self.weights, self.bias = payload[0].copy(), payload[1].copy()

    def manifest_fields(self) -> dict[str, Any]:
        return _fields(self, (N_FEATURES, self.n_actions))


def kernels(torch: Any) -> dict[str, Any]:
    """What a network's exact bytes depend on beyond the seed and the settings: the torch
    build, the CPU kernels ATen dispatches to (AVX512, AVX2, default), the BLAS, and the two
    environment variables that pin them (``ATEN_CPU_CAPABILITY``, ``MKL_CBWR``). The same
    values give the same bytes on the same kind of CPU; another CPU may round differently."""
    import os
    import re

    blas = re.search(r"BLAS_INFO=([^,\s]+)", torch.__config__.show())
    return {
        "torch": str(torch.__version__), "aten_cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "blas": blas.group(1) if blas else None,
        "ATEN_CPU_CAPABILITY": os.environ.get("ATEN_CPU_CAPABILITY"), "MKL_CBWR": os.environ.get("MKL_CBWR"),
    }


def choose_kernels(kernels: str) -> None:
    """With ``portable`` kernels, set ATen's and MKL's variables before torch loads; a
    process that loaded torch with other kernels is refused in one line."""
    import os
    import sys

    from uarm_tui.learn.network_config import PORTABLE, PORTABLE_ENVIRONMENT

    if kernels != PORTABLE:
        return
    if "torch" not in sys.modules:
        os.environ.update(PORTABLE_ENVIRONMENT)
        return
    import torch

    if str(torch.backends.cpu.get_cpu_capability()) != "DEFAULT" or os.environ.get("MKL_CBWR") != "COMPATIBLE":
        raise UarmError(
            'learn.network.kernels = "portable" must be chosen before torch loads, and this process loaded it with '
            f"{torch.backends.cpu.get_cpu_capability()} kernels: start it with ATEN_CPU_CAPABILITY=default MKL_CBWR=COMPATIBLE"
        )


def require_torch(kernels: str = "native") -> Any:
    """Import torch (one thread, deterministic algorithms; ``kernels``: [learn.network]'s), or
    fail in one line saying how to install it."""
    choose_kernels(kernels)
    try:
        import torch
    except ImportError:
        raise UarmError(INSTALL_HINT) from None
    torch.set_num_threads(1)  # one thread: determinism, and no oversubscription beside sweeps or actors
    torch.use_deterministic_algorithms(True)
    return torch


def parameter_shapes(sizes: tuple[int, ...]) -> list[tuple[str, tuple[int, ...]]]:
    """The MLP's parameters in ``state_dict`` order: ``2k.weight``, ``2k.bias`` for
    the k-th linear layer (the ReLUs between them have none)."""
    out: list[tuple[str, tuple[int, ...]]] = []
    for k, (fan_in, fan_out) in enumerate(zip(sizes, sizes[1:])):
        out += [(f"{2 * k}.weight", (fan_out, fan_in)), (f"{2 * k}.bias", (fan_out,))]
    return out


def parameter_count(sizes: tuple[int, ...]) -> int:
    return sum(math.prod(shape) for _, shape in parameter_shapes(sizes))


def mlp(torch: Any, sizes: tuple[int, ...], generator: Any) -> Any:
    """Linear layers with ReLU between them. With a generator, PyTorch's default
    initialisation (uniform in +-1/sqrt(fan_in), weights and biases) drawn from
    it, never from torch's global generator; without one, zeros."""
    layers: list[Any] = []
    for k, (fan_in, fan_out) in enumerate(zip(sizes, sizes[1:])):
        layer = torch.nn.utils.skip_init(torch.nn.Linear, fan_in, fan_out)
        with torch.no_grad():
            if generator is None:
                layer.weight.zero_()
                layer.bias.zero_()
            else:
                bound = 1.0 / fan_in**0.5
                layer.weight.copy_(torch.rand((fan_out, fan_in), generator=generator) * 2 * bound - bound)
                layer.bias.copy_(torch.rand((fan_out,), generator=generator) * 2 * bound - bound)
        layers.append(layer)
        if k < len(sizes) - 2:
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers)


class NetworkValues(_FunctionValues):
    """DQN's online network (what the values are), its target network and Adam's
    state (what resuming keeps)."""

    kind = DQN

    def __init__(self, n_states: int, n_actions: int, network: NetworkConfig, seed: int | None) -> None:
        super().__init__(n_states, n_actions)
        self.network = network
        self.layers = network.layer_sizes(N_FEATURES, self.n_actions)
        count = parameter_count(self.layers)
        if count > MAX_PARAMETERS:
            raise UarmError(f"learn.network: {count:,} parameters; at most {MAX_PARAMETERS:,} are supported")
        torch = self.torch = require_torch(network.kernels)
        generator = None if seed is None else torch.Generator().manual_seed(int(seed))
        self.online = mlp(torch, self.layers, generator)
        self.target = mlp(torch, self.layers, None)
        self.target.load_state_dict(self.online.state_dict())
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=network.learn_rate)
        self.gradient_steps = 0
        self.env_steps = 0

    def action_values(self, obs: Any) -> np.ndarray:
        x = self.torch.from_numpy(as_features(obs, N_FEATURES).astype(np.float32))
        with self.torch.no_grad():
            return self.online(x).double().numpy()

    def batch_values(self, observations: np.ndarray) -> np.ndarray:
        """``action_values`` of many observations at once (float64, one row each)."""
        with self.torch.no_grad():
            return self.online(self.torch.from_numpy(np.asarray(observations, dtype=np.float32))).double().numpy()

    def copy(self) -> "NetworkValues":
        other = NetworkValues(self.n_states, self.n_actions, self.network, None)
        other.load_arrays(self.to_arrays())
        other.learnt_from, other.blocked = self.learnt_from, self.blocked
        return other

    # --- saving --------------------------------------------------------------------
    def _flat(self, module: Any) -> np.ndarray:
        return np.concatenate([t.detach().reshape(-1).numpy() for t in module.state_dict().values()]).astype("<f4")

    def _moments(self) -> tuple[np.ndarray, np.ndarray, int]:
        state = self.optimizer.state_dict()["state"]
        avg, sq, steps = [], [], 0
        for k, p in enumerate(self.online.parameters()):
            moments = state.get(k)
            avg.append((moments["exp_avg"] if moments else self.torch.zeros_like(p)).reshape(-1).numpy())
            sq.append((moments["exp_avg_sq"] if moments else self.torch.zeros_like(p)).reshape(-1).numpy())
            steps = int(moments["step"]) if moments else steps
        return np.concatenate(avg).astype("<f4"), np.concatenate(sq).astype("<f4"), steps

    def to_arrays(self) -> dict[str, np.ndarray]:
        avg, sq, adam_steps = self._moments()
        counters = np.array([adam_steps, self.gradient_steps, self.env_steps], dtype="<i8")
        return {"online": self._flat(self.online), "target": self._flat(self.target), "adam_exp_avg": avg,
                "adam_exp_avg_sq": sq, "counters": counters}

    def published(self, changed: Any = None) -> np.ndarray:
        """The online network's weights (what acting reads), flat float32."""
        return self._flat(self.online)

    def receive(self, payload: np.ndarray) -> None:
        self._load_flat(self.online, payload)

    def _unflatten(self, flat: np.ndarray) -> list[Any]:
        out, at = [], 0
        for _, shape in parameter_shapes(self.layers):
            n = math.prod(shape)
            out.append(self.torch.from_numpy(np.array(flat[at:at + n], dtype=np.float32).reshape(shape)))
            at += n
        return out

    def _load_flat(self, module: Any, flat: np.ndarray) -> None:
        names = (n for n, _ in parameter_shapes(self.layers))
        module.load_state_dict(dict(zip(names, self._unflatten(flat))))

    def load_arrays(self, arrays: Mapping[str, np.ndarray]) -> None:
        torch = self.torch
        unflatten = self._unflatten
        for name, module in (("online", self.online), ("target", self.target)):
            self._load_flat(module, arrays[name])
        adam_steps, self.gradient_steps, self.env_steps = (int(v) for v in arrays["counters"])
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=self.network.learn_rate)
        if adam_steps:
            saved = self.optimizer.state_dict()
            saved["state"] = {
                k: {"step": torch.tensor(float(adam_steps)), "exp_avg": a, "exp_avg_sq": b}
                for k, (a, b) in enumerate(zip(unflatten(arrays["adam_exp_avg"]), unflatten(arrays["adam_exp_avg_sq"])))
            }
            self.optimizer.load_state_dict(saved)

    def manifest_fields(self) -> dict[str, Any]:
        return {**_fields(self, self.layers), "kernels": kernels(self.torch)}


# --- storage: validation before reading, then loading ------------------------------------
def _check_common(manifest: Mapping[str, Any], n_actions: int) -> tuple[int, ...] | str:
    if manifest.get("features") != list(FEATURE_NAMES):
        return "made for another feature layout than this uarm-tui's (manifest: features)"
    layers = manifest.get("layers")
    if not (isinstance(layers, list) and 2 <= len(layers) <= 6 and all(type(v) is int and 1 <= v <= 4096 for v in layers)):
        return "manifest: layers must be a list of 2 to 6 layer sizes"
    if layers[0] != N_FEATURES or layers[-1] != n_actions:
        return f"manifest: layers {layers} do not fit {N_FEATURES} features and the scene's {n_actions} actions"
    return tuple(layers)


def _check_linear(manifest: Mapping[str, Any], shapes: Mapping[str, tuple[int, ...]], n_states: int, n_actions: int) -> str | None:
    layers = _check_common(manifest, n_actions)
    if isinstance(layers, str):
        return layers
    if shapes["weights"] != (n_actions, N_FEATURES) or shapes["bias"] != (n_actions,):
        return f"weights {shapes['weights']} and bias {shapes['bias']}: expected ({n_actions}, {N_FEATURES}) and ({n_actions},)"
    return None


def _load_linear(arrays: Mapping[str, np.ndarray], manifest: Mapping[str, Any], n_states: int, n_actions: int) -> LinearValues:
    if not all(np.all(np.isfinite(a)) for a in arrays.values()):
        raise ValueError("weights contain NaN or infinity")
    values = LinearValues(n_states, n_actions)
    values.learnt_from = _learnt_from(manifest, n_states)
    values.weights, values.bias = np.array(arrays["weights"], dtype=np.float64), np.array(arrays["bias"], dtype=np.float64)
    return values


def _check_dqn(manifest: Mapping[str, Any], shapes: Mapping[str, tuple[int, ...]], n_states: int, n_actions: int) -> str | None:
    layers = _check_common(manifest, n_actions)
    if isinstance(layers, str):
        return layers
    count = parameter_count(layers)
    if count > MAX_PARAMETERS:
        return f"manifest: layers {list(layers)} make {count:,} parameters; at most {MAX_PARAMETERS:,} are supported"
    for name in ("online", "target", "adam_exp_avg", "adam_exp_avg_sq"):
        if shapes[name] != (count,):
            return f"{name} has shape {shapes[name]}, expected ({count},) for layers {list(layers)}"
    if shapes["counters"] != (3,):
        return f"counters has shape {shapes['counters']}, expected (3,)"
    return None


def _load_dqn(arrays: Mapping[str, np.ndarray], manifest: Mapping[str, Any], n_states: int, n_actions: int) -> NetworkValues:
    from uarm_tui.learn.config import learn_from_mapping

    network = learn_from_mapping(manifest["learn"], "manifest").network
    if list(network.layer_sizes(N_FEATURES, n_actions)) != list(manifest["layers"]):
        raise ValueError(f"manifest: layers {manifest['layers']} do not match its learn.network settings")
    for name, a in arrays.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or infinity")
    if np.any(arrays["counters"] < 0):
        raise ValueError("counters must not be negative")
    values = NetworkValues(n_states, n_actions, network, None)
    values.learnt_from = _learnt_from(manifest, n_states)
    values.load_arrays(arrays)
    return values


LINEAR_STORAGE = ValuesKind(LINEAR, {"weights": ("<f8", 2), "bias": ("<f8", 1)}, _check_linear, _load_linear)
DQN_STORAGE = ValuesKind(
    DQN,
    {"online": ("<f4", 1), "target": ("<f4", 1), "adam_exp_avg": ("<f4", 1), "adam_exp_avg_sq": ("<f4", 1), "counters": ("<i8", 1)},
    _check_dqn, _load_dqn,
)
