"""rsl-rl's behaviour-cloning distillation with each gradient step replayed as one CUDA graph.

Why: the distillation stage's update (numbers page: 120 steps per env, 10 epochs, gradient length
2) is 600 gradient steps, each two student forwards, a loss, a backward, gradient clipping and
Adam, and rsl-rl reads the loss back to the host after every forward (``behavior_loss.item()``,
1200 host syncs per update). On an H100 at 4096 envs a distillation iteration took ~6 s of which
the rollout is ~1.2 s (fifth session, docs/training.md).

What changes, and what does not. The loss (rsl-rl's ``loss_fn`` per time step, summed over the
gradient length), the order of time steps, the clipping, Adam and the student's normaliser update
are rsl-rl's; ``tests/test_graphed_distillation.py`` checks the student's weights and the logged
loss after an update against ``rsl_rl.algorithms.Distillation.update`` on the same rollout. To
make the step capturable:

* the step reads its time steps through a static index buffer, so one captured graph serves every
  gradient step of every update;
* the logged loss is summed on the device and read once per update;
* Adam is created with ``capturable=True`` on CUDA (its step counters live on the device).

Feed-forward students and teachers only (for a recurrent one the hidden state is carried across
steps: use rsl-rl's update); mixed precision, multi-GPU and ``num_steps_per_env`` not divisible by
the gradient length are refused with a message that says to turn ``agent.graphed_update`` off.
"""

from __future__ import annotations

import torch
from torch import nn

from rsl_rl.algorithms import Distillation
from robot_rl.training.step_graph import (CapturedStep, HasCapturedStep, buffers_kept_in_place,
                                          make_optimizer_capturable, portable_optimizer_state)
from robot_rl.training.rsl_rl_version import rsl_rl_major, update_result

# rsl-rl-lib 5.x or 6.x; another major version fails here, saying what to install
RSL_RL_MAJOR = rsl_rl_major()


class GraphedDistillation(HasCapturedStep, Distillation):
    """``rsl_rl.algorithms.Distillation`` whose gradient step is captured once and replayed (CUDA)."""

    def __init__(self, student, teacher, storage, *args, optimizer: str = "adam", **kwargs) -> None:
        super().__init__(student, teacher, storage, *args, optimizer=optimizer, **kwargs)
        steps = storage.num_transitions_per_env
        unsupported = [name for name, on in (
            ("a recurrent student or teacher", student.is_recurrent or teacher.is_recurrent),
            ("mixed precision", self.use_mixed_precision),
            ("multi-GPU training", self.is_multi_gpu),
            (f"optimizer {optimizer!r} (Adam only)", optimizer != "adam"),
            (f"num_steps_per_env {steps} not a multiple of gradient_length {self.gradient_length}",
             steps % self.gradient_length != 0),
        ) if on]
        if unsupported:
            raise ValueError(f"agent.graphed_update=true does not support {', '.join(unsupported)}; "
                             "set agent.graphed_update=false for this run")
        cuda = torch.device(self.device).type == "cuda"
        # rsl-rl's Adam with its defaults; capturable keeps the step counters on the device
        self.optimizer = torch.optim.Adam(self.student.parameters(), lr=self.learning_rate,
                                          capturable=cuda, foreach=cuda)
        self._loss_sum = torch.zeros((), device=self.device)
        # row i: the time steps of the i-th gradient step of an epoch, [steps / gradient_length, gradient_length]
        self._all_steps = torch.arange(steps, device=self.device).view(-1, self.gradient_length)
        self._t = torch.zeros(self.gradient_length, dtype=torch.long, device=self.device)
        self._captured = CapturedStep(self._step, self.device, "distillation gradient step", "agent.graphed_update")
        self._bound: tuple | None = None

    def _bind(self) -> None:
        """A re-allocated rollout buffer invalidates the captured graph (it reads by address)."""
        st = self.storage
        key = (tuple(t.data_ptr() for t in st.observations.values()), st.privileged_actions.data_ptr())
        if key != self._bound:
            self._captured.reset()
            self._bound = key

    def _step(self) -> None:
        """One gradient step over the time steps ``self._t`` of the rollout, host-free."""
        st = self.storage
        obs = st.observations[self._t]  # [gradient_length, num_envs, ...]
        targets = st.privileged_actions[self._t]
        actions = self.student(obs.flatten(0, 1)).view_as(targets)
        # rsl-rl: the sum over the gradient length of the loss of each time step (a mean over envs
        # and actions)
        per_step = torch.stack([self.loss_fn(actions[j], targets[j]) for j in range(self.gradient_length)])
        loss = per_step.sum()
        self.optimizer.zero_grad(set_to_none=False)  # gradients stay where the graph wrote them
        loss.backward()
        if self.max_grad_norm:
            nn.utils.clip_grad_norm_(self.student.parameters(), self.max_grad_norm)
        self.optimizer.step()
        self._loss_sum += per_step.detach().sum()

    def update(self):
        """Same contract as the installed ``Distillation.update``: epochs over the stored rollout, the
        mean loss (5.x), or the mean loss and the learning rate and student std (6.x)."""
        self.num_updates += 1
        self._bind()
        self._loss_sum.zero_()
        for _ in range(self.num_learning_epochs):
            for row in self._all_steps:
                self._t.copy_(row)
                self._captured()
        with buffers_kept_in_place(self._raw_student):
            self.student.update_normalization(self.storage.observations.flatten(0, 1))
        count = self.num_learning_epochs * self.storage.num_transitions_per_env
        mean_behavior_loss = float(self._loss_sum) / count  # the one host read
        self.storage.clear()
        stats = {"Optimizer/learning_rate": self.learning_rate}
        if RSL_RL_MAJOR >= 6 and self.student.distribution is not None:  # as 6.x's update (a host read)
            stats["Model/mean_policy_std"] = self.student.output_std.mean().item()
        return update_result({"behavior": mean_behavior_loss}, stats)

    def save(self) -> dict:
        """rsl-rl's checkpoint, with the optimiser state in the form plain Distillation loads."""
        saved = super().save()
        portable_optimizer_state(saved["optimizer_state_dict"])
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """rsl-rl's load; then Adam capturable again. The captured graph is dropped: loaded weights
        and optimiser state may be new memory."""
        out = super().load(loaded_dict, load_cfg, strict)
        make_optimizer_capturable(self.optimizer, self.device)
        self._captured.reset()
        return out
