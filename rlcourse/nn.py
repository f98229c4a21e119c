"""The smallest neural-network toolkit the deep chapters need, in numpy.

A network is a :class:`Sequential` stack of layers. Each layer has ``forward(x)``, which keeps
what its backward pass will need, and ``backward(grad_out)``, which returns the gradient with
respect to its input and stores the gradients of its parameters (``grads``, in the order of
``params``). One backward pass is the chain rule read from the loss back to the input:

.. math::
    y = xW + b, \\qquad
    \\frac{\\partial L}{\\partial W} = x^\\top \\frac{\\partial L}{\\partial y}, \\quad
    \\frac{\\partial L}{\\partial b} = \\sum_i \\frac{\\partial L}{\\partial y_i}, \\quad
    \\frac{\\partial L}{\\partial x} = \\frac{\\partial L}{\\partial y} W^\\top.

Everything is float32 by default (fast in the training loops); pass ``dtype=np.float64`` to
check gradients by finite differences (:func:`numerical_gradient`). Losses return the loss
and its gradient with respect to the prediction; optimisers update the parameter arrays in
place. See Goodfellow, Bengio & Courville (2016), chapter 6, for backpropagation, and Kingma &
Ba (2015) for Adam.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence

import numpy as np

__all__ = [
    "SGD",
    "Adam",
    "Dense",
    "RMSprop",
    "ReLU",
    "Sequential",
    "Tanh",
    "clip_grad_norm",
    "huber_loss",
    "mlp",
    "mse_loss",
    "numerical_gradient",
]


class Dense:
    """A fully connected layer ``y = x W + b``.

    Parameters
    ----------
    n_in, n_out : int
        Input and output widths; ``W`` has shape (n_in, n_out), ``b`` shape (n_out,).
    rng : numpy.random.Generator
        Source of the initial weights.
    gain : float
        Scale of the orthogonal initialisation (:math:`\\sqrt 2` suits a ReLU that follows,
        1 a linear or tanh output, 0.01 a policy's logits); biases start at 0. Orthogonal
        initialisation keeps the signal's scale through deep stacks (Saxe et al. 2014) and is
        what Stable-Baselines3 uses, which keeps the comparison in ``benchmarks/`` fair.
    dtype : numpy dtype
        float32 for training, float64 for gradient checks.
    """

    def __init__(
        self,
        n_in: int,
        n_out: int,
        *,
        rng: np.random.Generator,
        gain: float = np.sqrt(2.0),
        dtype: type = np.float32,
    ) -> None:
        a = rng.standard_normal((max(n_in, n_out), min(n_in, n_out)))
        q, r = np.linalg.qr(a)
        q = q * np.sign(np.diag(r))  # a uniformly random orthogonal matrix, not QR's bias
        w = q if n_in >= n_out else q.T
        self.W = np.ascontiguousarray(gain * w[:n_in, :n_out], dtype=dtype)
        self.b = np.zeros(n_out, dtype=dtype)
        self.dW = np.zeros_like(self.W)
        self.db = np.zeros_like(self.b)
        self._x: np.ndarray | None = None

    @property
    def params(self) -> list[np.ndarray]:
        return [self.W, self.b]

    @property
    def grads(self) -> list[np.ndarray]:
        return [self.dW, self.db]

    def forward(self, x: np.ndarray) -> np.ndarray:
        """(N, n_in) → (N, n_out); remembers ``x`` for :meth:`backward`."""
        self._x = x
        return self.predict(x)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """:meth:`forward` without remembering anything (inference)."""
        y = x @ self.W
        y += self.b
        return y

    def backward(self, grad_out: np.ndarray) -> np.ndarray:
        """(N, n_out) → (N, n_in); sets ``dW`` and ``db`` (overwrites, does not add)."""
        if self._x is None:
            raise RuntimeError("backward() before forward()")
        np.matmul(self._x.T, grad_out, out=self.dW)
        np.sum(grad_out, axis=0, out=self.db)
        return grad_out @ self.W.T


class ReLU:
    """``max(0, x)``; its gradient passes where the input was positive.

    The mask is kept as 0.0 and 1.0 in the input's dtype (a float times a float is several
    times faster in numpy than a float times a bool, and gives the same numbers), and
    :meth:`predict` takes the maximum with an array of zeros (numpy's maximum against a scalar
    is not vectorised).
    """

    params: list[np.ndarray] = []
    grads: list[np.ndarray] = []

    def __init__(self) -> None:
        self._zeros = np.zeros(0)

    def forward(self, x: np.ndarray) -> np.ndarray:
        self._mask = (x > 0).astype(x.dtype)
        return x * self._mask

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``forward`` without remembering anything (inference)."""
        if self._zeros.shape != x.shape or self._zeros.dtype != x.dtype:
            self._zeros = np.zeros_like(x)
        return np.maximum(x, self._zeros)

    def backward(self, grad_out: np.ndarray) -> np.ndarray:
        return grad_out * self._mask


class Tanh:
    """``tanh(x)``; its derivative is :math:`1 - \\tanh^2 x`."""

    params: list[np.ndarray] = []
    grads: list[np.ndarray] = []

    def forward(self, x: np.ndarray) -> np.ndarray:
        self._y = np.tanh(x)
        return self._y

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``forward`` without remembering anything (inference)."""
        return np.tanh(x)

    def backward(self, grad_out: np.ndarray) -> np.ndarray:
        return grad_out * (1.0 - self._y * self._y)


Layer = Dense | ReLU | Tanh


class Sequential:
    """Layers applied in order; the backward pass runs them in reverse.

    Parameters
    ----------
    layers : sequence of layers
        Each with ``forward``, ``backward``, ``params`` and ``grads``.
    """

    def __init__(self, layers: Sequence[Layer]) -> None:
        self.layers = list(layers)

    def forward(self, x: np.ndarray) -> np.ndarray:
        for layer in self.layers:
            x = layer.forward(x)
        return x

    __call__ = forward

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The output of ``forward``, keeping nothing for a backward pass: for acting and
        for targets, where no gradient flows (a little faster, and the caches of the last
        ``forward`` stay those :meth:`backward` needs)."""
        for layer in self.layers:
            x = layer.predict(x)
        return x

    def backward(self, grad_out: np.ndarray) -> np.ndarray:
        """Back-propagate ``dL/d output`` (filling every layer's ``grads``); return ``dL/d x``."""
        for layer in reversed(self.layers):
            grad_out = layer.backward(grad_out)
        return grad_out

    def parameters(self) -> list[np.ndarray]:
        """The parameter arrays (updated in place by the optimisers)."""
        return [p for layer in self.layers for p in layer.params]

    def gradients(self) -> list[np.ndarray]:
        """The gradient arrays, in the order of :meth:`parameters`."""
        return [g for layer in self.layers for g in layer.grads]

    def copy(self) -> Sequential:
        """An independent copy (a DQN's target network starts as one)."""
        return copy.deepcopy(self)

    def load_from(self, other: Sequential) -> None:
        """Hard update: copy ``other``'s parameters into this network, in place."""
        for mine, theirs in zip(self.parameters(), other.parameters(), strict=True):
            mine[...] = theirs

    def soft_update(self, other: Sequential, tau: float) -> None:
        """Polyak averaging :math:`\\theta^- \\leftarrow (1-\\tau)\\theta^- + \\tau\\theta`."""
        for mine, theirs in zip(self.parameters(), other.parameters(), strict=True):
            mine *= 1.0 - tau
            mine += tau * theirs

    def n_parameters(self) -> int:
        """Number of scalar parameters."""
        return int(sum(p.size for p in self.parameters()))


def mlp(
    sizes: Sequence[int],
    *,
    rng: np.random.Generator,
    activation: str = "relu",
    out_gain: float = 1.0,
    dtype: type = np.float32,
) -> Sequential:
    """A multilayer perceptron ``sizes[0] → … → sizes[-1]`` with a linear output.

    Parameters
    ----------
    sizes : sequence of int
        Widths, input first, e.g. ``(4, 64, 64, 2)``.
    rng : numpy.random.Generator
        Source of the initial weights.
    activation : {"relu", "tanh"}
        Hidden nonlinearity.
    out_gain : float
        Initial scale of the output layer (0.01 for policy logits, 1 for values).
    dtype : numpy dtype
        float32 for training, float64 for gradient checks.
    """
    hidden = {"relu": ReLU, "tanh": Tanh}
    if activation not in hidden:
        raise ValueError(f"activation must be 'relu' or 'tanh', got {activation!r}")
    if len(sizes) < 2:
        raise ValueError("an MLP needs at least an input and an output size")
    gain = np.sqrt(2.0) if activation == "relu" else 5.0 / 3.0
    layers: list[Layer] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=False)):
        last = i == len(sizes) - 2
        layers.append(Dense(n_in, n_out, rng=rng, gain=out_gain if last else gain, dtype=dtype))
        if not last:
            layers.append(hidden[activation]())
    return Sequential(layers)


def mse_loss(
    pred: np.ndarray, target: np.ndarray, *, axis: int | None = None
) -> tuple[float | np.ndarray, np.ndarray]:
    """Mean squared error :math:`L = \\frac1N\\sum_i (\\hat y_i - y_i)^2` and ``dL/d pred``.

    Parameters
    ----------
    pred, target : numpy.ndarray
    axis : int, optional
        Average over this axis only: one loss per index of the others (independent problems
        side by side, e.g. the runs of :func:`rlcourse.dqn_runs.train_runs`). By default the
        mean is over all elements.

    Returns
    -------
    loss : float, or numpy.ndarray if ``axis`` is given
    grad : numpy.ndarray
        Same shape as ``pred``: :math:`2(\\hat y - y)/N`, with N the number of elements
        averaged.
    """
    diff = pred - target
    n = diff.size if axis is None else diff.shape[axis]
    loss = np.add.reduce(diff * diff, axis=axis) / n  # np.mean's numbers, without its overhead
    return (float(loss) if axis is None else loss), (2.0 / n) * diff


def huber_loss(
    pred: np.ndarray, target: np.ndarray, delta: float = 1.0, *, axis: int | None = None
) -> tuple[float | np.ndarray, np.ndarray]:
    """Huber loss, the mean of :math:`\\tfrac12 d^2` for :math:`|d| \\le \\delta` and
    :math:`\\delta(|d| - \\tfrac12\\delta)` beyond, with :math:`d = \\hat y - y`.

    Its gradient is ``clip(d, -delta, delta) / N``: quadratic near zero, bounded for the
    large TD errors early in training. DQN clipped its error term to [-1, 1] in exactly this
    sense (Mnih et al. 2015, Methods); with ``delta=1`` this equals PyTorch's ``smooth_l1_loss``
    that Stable-Baselines3 uses. ``axis`` is that of :func:`mse_loss`.
    """
    diff = pred - target
    size = np.abs(diff)
    loss = np.where(size <= delta, 0.5 * diff * diff, delta * (size - 0.5 * delta))
    n = diff.size if axis is None else diff.shape[axis]
    value = np.add.reduce(loss, axis=axis) / n  # np.mean's numbers, without its overhead
    # minimum(maximum(.)) is np.clip without its Python-level overhead
    grad = np.minimum(np.maximum(diff, -delta), delta) / n
    return (float(value) if axis is None else value), grad


def clip_grad_norm(grads: Sequence[np.ndarray], max_norm: float) -> float:
    """Scale all gradients together, in place, so that their joint L2 norm is ≤ ``max_norm``.

    Returns the norm before clipping (worth logging: a growing norm is an early sign of
    divergence).
    """
    norm = float(np.sqrt(sum(float(np.vdot(g, g)) for g in grads)))
    if norm > max_norm:
        scale = max_norm / (norm + 1e-6)
        for g in grads:
            g *= scale
    return norm


class SGD:
    """Stochastic gradient descent :math:`\\theta \\leftarrow \\theta - \\alpha g`, optionally
    with momentum :math:`v \\leftarrow \\mu v + g,\\ \\theta \\leftarrow \\theta - \\alpha v`."""

    def __init__(self, params: Sequence[np.ndarray], lr: float, momentum: float = 0.0) -> None:
        self.params = list(params)
        self.lr = lr
        self.momentum = momentum
        self._v = [np.zeros_like(p) for p in self.params]

    def step(self, grads: Sequence[np.ndarray]) -> None:
        for p, g, v in zip(self.params, grads, self._v, strict=True):
            if self.momentum:
                v *= self.momentum
                v += g
                g = v
            p -= self.lr * g


_FLUSH_EVERY = 16  # Adam steps between two flushes of subnormal moments


class Adam:
    """Adam (Kingma & Ba 2015, Algorithm 1), updating the parameter arrays in place:

    .. math::
        m \\leftarrow \\beta_1 m + (1-\\beta_1) g, \\quad
        v \\leftarrow \\beta_2 v + (1-\\beta_2) g^2, \\quad
        \\theta \\leftarrow \\theta - \\alpha \\frac{\\hat m}{\\sqrt{\\hat v} + \\epsilon},

    with the bias corrections :math:`\\hat m = m/(1-\\beta_1^t)` and
    :math:`\\hat v = v/(1-\\beta_2^t)`.

    The moments of all the parameters are kept in one flat array each, so that a step is a
    few operations on one long array (computed in place, ``out=``) rather than many on small
    ones: the same numbers, at a fraction of numpy's cost per call. Every few steps, moments
    that have decayed below the smallest normal float are set to 0, what a processor's
    flush-to-zero mode does: the moments of a dead ReLU unit decay geometrically, and
    subnormal arithmetic is tens of times slower on x86. Their contribution to a step is below
    :math:`10^{-30}`, so nothing else changes.
    """

    def __init__(
        self,
        params: Sequence[np.ndarray],
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = list(params)
        self.lr = lr
        self.beta1, self.beta2 = betas
        self.eps = eps
        self.t = 0
        n = sum(p.size for p in self.params)
        dtype = np.result_type(*self.params) if self.params else np.float32
        self._m, self._v = np.zeros(n, dtype), np.zeros(n, dtype)
        self._g, self._a, self._b = np.empty(n, dtype), np.empty(n, dtype), np.empty(n, dtype)
        # parameter i is entries [ends[i] - size, ends[i]) of the flat arrays
        ends = np.cumsum([p.size for p in self.params], dtype=int)
        self._slices = [slice(e - p.size, e) for p, e in zip(self.params, ends, strict=True)]

    def step(self, grads: Sequence[np.ndarray]) -> None:
        self.t += 1
        # The bias corrections fold into one step size (Kingma & Ba 2015, end of section 2).
        lr_t = float(self.lr * np.sqrt(1.0 - self.beta2**self.t) / (1.0 - self.beta1**self.t))
        eps_t = float(self.eps * np.sqrt(1.0 - self.beta2**self.t))
        m, v, g, a, b = self._m, self._v, self._g, self._a, self._b
        if len(grads) == 1 and grads[0].shape == g.shape:
            g = grads[0]  # already one flat vector (read only): no copy
        else:
            np.concatenate([x.ravel() for x in grads], out=g)
        m *= self.beta1
        m += np.multiply(g, 1.0 - self.beta1, out=a)
        v *= self.beta2
        v += np.multiply(np.multiply(g, g, out=a), 1.0 - self.beta2, out=a)
        if self.t % _FLUSH_EVERY == 0:
            tiny = np.finfo(m.dtype).smallest_normal
            m[np.abs(m) < tiny] = 0.0
            v[v < tiny] = 0.0
        # b = lr_t * m / (sqrt(v) + eps_t), in the order of the formula
        np.add(np.sqrt(v, out=a), eps_t, out=a)
        np.divide(np.multiply(m, lr_t, out=b), a, out=b)
        for p, s in zip(self.params, self._slices, strict=True):
            p -= b[s].reshape(p.shape)


class RMSprop:
    """RMSprop (Tieleman & Hinton 2012, lecture 6.5), as PyTorch defines it, in place:

    .. math::
        v \\leftarrow \\alpha v + (1-\\alpha) g^2, \\quad
        \\theta \\leftarrow \\theta - \\eta \\frac{g}{\\sqrt v + \\epsilon}.

    A2C's optimiser (Mnih et al. 2016, section 8; Stable-Baselines3 uses ``alpha=0.99``,
    ``eps=1e-5``).
    """

    def __init__(
        self,
        params: Sequence[np.ndarray],
        lr: float = 7e-4,
        alpha: float = 0.99,
        eps: float = 1e-5,
    ) -> None:
        self.params = list(params)
        self.lr, self.alpha, self.eps = lr, alpha, eps
        self._v = [np.zeros_like(p) for p in self.params]
        self._a = [np.empty_like(p) for p in self.params]
        self._b = [np.empty_like(p) for p in self.params]

    def step(self, grads: Sequence[np.ndarray]) -> None:
        # In place into two scratch arrays per parameter (out=): the formula's operations in
        # its order, without allocating a temporary for each.
        for p, g, v, a, b in zip(self.params, grads, self._v, self._a, self._b, strict=True):
            v *= self.alpha
            v += np.multiply(np.multiply(g, g, out=a), 1.0 - self.alpha, out=a)
            np.add(np.sqrt(v, out=b), self.eps, out=b)
            p -= np.divide(np.multiply(g, self.lr, out=a), b, out=a)


def numerical_gradient(f: Callable[[], float], x: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Central finite differences :math:`(f(x + \\epsilon e_i) - f(x - \\epsilon e_i))/2\\epsilon`
    of a scalar function of the array ``x`` (changed in place and restored).

    ``f`` takes no argument: it reads ``x`` (e.g. a layer's ``W``) where it lives. Use float64
    arrays; float32 rounding swamps the differences.
    """
    grad = np.zeros(x.shape, dtype=np.float64)
    for i in np.ndindex(x.shape):
        old = x[i]
        x[i] = old + eps
        up = f()
        x[i] = old - eps
        down = f()
        x[i] = old
        grad[i] = (up - down) / (2.0 * eps)
    return grad
