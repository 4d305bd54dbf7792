"""rsl-rl's PPO with each minibatch step replayed as one CUDA graph.

Why: at 4096 envs x 24 steps the update is 20 minibatch steps of a few hundred small kernels each
(forward, losses, backward, clipping, Adam), and rsl-rl reads four values back to the host in every
step (the adaptive learning rate's ``if kl_mean > ...`` and three ``.item()`` for the logged
losses). The GPU then waits for Python between kernels: the update measured 0.17 s on an H100
against ~70 ms for the same arithmetic in the device probe (docs/benchmarks.md).

What changes, and what does not. The losses, the clipping, the adaptive learning-rate rule, the
minibatch order (one ``randperm`` per update, as rsl-rl's generator) and the normaliser update
are rsl-rl's; ``tests/test_graphed_ppo.py`` checks the weights after an update against
``rsl_rl.algorithms.PPO.update`` on the same rollout. To make the step capturable:

* the learning rate is a device tensor that the step itself updates with ``torch.where``
  (Adam with ``capturable=True`` reads it on the device);
* the three logged losses are summed on the device and read once per update;
* the step gathers its minibatch from the rollout storage through a static index buffer, so one
  captured graph serves every minibatch of every update.

On the CPU (and wherever capture is unavailable) the same step runs eagerly: identical results,
still without the per-step host reads. Warm-up, capture and a failed capture are
``robot_rl.training.step_graph.CapturedStep``'s. Plain MLP PPO only: recurrent models, RND,
symmetry, mixed precision and multi-GPU runs are refused with a message that says to turn
``agent.graphed_update`` off.
"""

from __future__ import annotations

from itertools import chain

import torch
from torch import nn

from rsl_rl.algorithms import PPO
from robot_rl.training.sampling import make_sampling_host_free
from robot_rl.training.step_graph import (CapturedStep, HasCapturedStep, buffers_kept_in_place,
                                          make_optimizer_capturable, portable_optimizer_state)
from robot_rl.training.rsl_rl_version import rsl_rl_major, update_result

# rsl-rl-lib 5.x or 6.x; another major version fails here, saying what to install
RSL_RL_MAJOR = rsl_rl_major()


class GraphedPPO(HasCapturedStep, PPO):
    """``rsl_rl.algorithms.PPO`` whose minibatch step is captured once and replayed (CUDA)."""

    def __init__(self, actor, critic, storage, *args, optimizer: str = "adam", graphed_act: bool = False,
                 **kwargs) -> None:
        super().__init__(actor, critic, storage, *args, optimizer=optimizer, **kwargs)
        unsupported = [name for name, on in (
            ("a recurrent actor or critic", actor.is_recurrent or critic.is_recurrent),
            ("RND", self.rnd is not None),
            ("symmetry augmentation", self.symmetry is not None),
            ("mixed precision", self.use_mixed_precision),
            ("multi-GPU training", self.is_multi_gpu),
            (f"optimizer {optimizer!r} (Adam only)", optimizer != "adam"),
        ) if on]
        if unsupported:
            raise ValueError(f"agent.graphed_update=true does not support {', '.join(unsupported)}; "
                             "set agent.graphed_update=false for this run")
        self._cuda = torch.device(self.device).type == "cuda"
        make_sampling_host_free(self.actor)  # rollout sampling without a host read (sampling.py)
        self._lr = torch.tensor(float(self.learning_rate), device=self.device)
        # Same parameters and defaults as rsl-rl's Adam; capturable keeps its step counters on the
        # device and lets it read the tensor learning rate inside the graph.
        self.optimizer = torch.optim.Adam(chain(self.actor.parameters(), self.critic.parameters()), lr=self._lr,
                                          capturable=self._cuda, foreach=self._cuda)
        self._loss_sums = torch.zeros(3, device=self.device)  # value, surrogate, entropy
        self._captured = CapturedStep(self._step, self.device, "PPO minibatch step", "agent.graphed_update")
        self._bound: tuple | None = None  # storage buffers the step reads, by data pointer
        self._idx: torch.Tensor | None = None
        self._advantages: torch.Tensor | None = None
        # the rollout's policy and value inference as one graph (AgentCfg.graphed_act)
        self.graphed_act = graphed_act
        self._act_in = None  # static copy of the observations act() is given
        self._act_shapes: dict | None = None  # their group shapes (others: size the buffers again)
        self._act_out: dict | None = None  # static outputs: actions, values, log_prob, params
        self._captured_act = CapturedStep(self._act_step, self.device, "PPO act", "agent.graphed_act")

    # ---- the minibatch step -------------------------------------------------------------------

    def _bind(self) -> None:
        """Flat views of the rollout buffers for the step to gather from; a changed buffer
        (re-allocated storage) invalidates the captured graph."""
        st = self.storage
        obs = st.observations.flatten(0, 1)
        flat = dict(actions=st.actions.flatten(0, 1), values=st.values.flatten(0, 1),
                    returns=st.returns.flatten(0, 1), old_log_prob=st.actions_log_prob.flatten(0, 1),
                    old_params=tuple(p.flatten(0, 1) for p in st.distribution_params))
        key = (tuple(t.data_ptr() for t in obs.values()), flat["actions"].data_ptr(), flat["values"].data_ptr(),
               flat["returns"].data_ptr(), flat["old_log_prob"].data_ptr(),
               tuple(p.data_ptr() for p in flat["old_params"]))
        batch = flat["actions"].shape[0]
        mini = batch // self.num_mini_batches
        if self._bound == key and self._idx is not None and self._idx.numel() == mini:
            return
        self._captured.reset()
        self._bound = key
        self._obs, self._flat = obs, flat
        self._idx = torch.zeros(mini, dtype=torch.long, device=self.device)
        self._advantages = torch.zeros_like(st.advantages.flatten(0, 1))

    def _step(self) -> None:
        """One PPO minibatch step on the rows ``self._idx`` of the rollout, host-free."""
        idx, f = self._idx, self._flat
        obs = self._obs[idx]
        actions, old_values, returns = f["actions"][idx], f["values"][idx], f["returns"][idx]
        old_log_prob = f["old_log_prob"][idx]
        old_params = tuple(p[idx] for p in f["old_params"])
        advantages = self._advantages[idx]
        if self.normalize_advantage_per_mini_batch:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)

        # the distribution at the current weights, without drawing the sample rsl-rl's forward draws
        # and discards (an RNG offset increment, which a capture refuses)
        self.actor.distribution.update(self.actor.mlp(self.actor.get_latent(obs)))
        log_prob = self.actor.get_output_log_prob(actions)
        values = self.critic(obs)
        params = self.actor.output_distribution_params
        entropy = self.actor.output_entropy

        if self.desired_kl is not None and self.schedule == "adaptive":
            with torch.no_grad():  # rsl-rl's rule, as a select on the device instead of an if
                kl = self.actor.get_kl_divergence(old_params, params).mean()
                lr = self._lr
                lower = torch.clamp(lr / 1.5, min=1e-5)
                higher = torch.clamp(lr * 1.5, max=1e-2)
                lr.copy_(torch.where(kl > self.desired_kl * 2.0, lower,
                                     torch.where((kl < self.desired_kl / 2.0) & (kl > 0.0), higher, lr)))

        ratio = torch.exp(log_prob - torch.squeeze(old_log_prob))
        adv = torch.squeeze(advantages)
        surrogate_loss = torch.max(-adv * ratio, -adv * torch.clamp(ratio, 1.0 - self.clip_param,
                                                                  1.0 + self.clip_param)).mean()
        if self.use_clipped_value_loss:
            value_clipped = old_values + (values - old_values).clamp(-self.clip_param, self.clip_param)
            value_loss = torch.max((values - returns).pow(2), (value_clipped - returns).pow(2)).mean()
        else:
            value_loss = (returns - values).pow(2).mean()
        entropy_mean = entropy.mean()
        loss = surrogate_loss + self.value_loss_coef * value_loss - self.entropy_coef * entropy_mean

        self.optimizer.zero_grad(set_to_none=False)  # gradients stay where the graph wrote them
        loss.backward()
        nn.utils.clip_grad_norm_(self.actor.parameters(), self.max_grad_norm)
        nn.utils.clip_grad_norm_(self.critic.parameters(), self.max_grad_norm)
        self.optimizer.step()
        self._loss_sums += torch.stack([value_loss, surrogate_loss, entropy_mean]).detach()

    # ---- the rollout's inference (agent.graphed_act) ------------------------------------------

    def _act_step(self) -> None:
        """rsl-rl's ``act`` arithmetic on the static observations into the static outputs. It draws
        the action sample: a CUDA-graph capture registers the default generator, so every replay
        draws new numbers."""
        out = self._act_out
        actions = self.actor(self._act_in, stochastic_output=True)
        out["actions"].copy_(actions)
        out["values"].copy_(self.critic(self._act_in))
        out["log_prob"].copy_(self.actor.get_output_log_prob(actions))
        for buf, p in zip(out["params"], self.actor.output_distribution_params):
            buf.copy_(p)

    def act(self, obs):
        """rsl-rl's ``act``. With ``graphed_act`` the first call runs rsl-rl's and sizes static
        buffers; later calls copy ``obs`` into them and run ``_act_step`` (on CUDA captured after a
        warm-up and replayed: one launch instead of ~60 per env step). The returned actions and
        the transition's tensors are those static buffers: rsl-rl copies them into its storage in
        ``process_env_step``, before the next call overwrites them. Called, as rsl-rl does, inside
        the rollout's ``torch.inference_mode``."""
        shapes = {k: tuple(v.shape) for k, v in obs.items()}
        if not self.graphed_act or self._act_in is None or self._act_shapes != shapes:
            actions = super().act(obs)
            if self.graphed_act:
                t = self.transition
                self._act_in, self._act_shapes = obs.clone(), shapes
                self._act_out = {"actions": actions.clone(), "values": t.values.clone(),
                                 "log_prob": t.actions_log_prob.clone(),
                                 "params": tuple(p.clone() for p in t.distribution_params)}
                self._captured_act.reset()
            return actions
        for k, v in obs.items():
            self._act_in[k].copy_(v)
        self._captured_act()
        t, out = self.transition, self._act_out
        t.hidden_states = (self.actor.get_hidden_state(), self.critic.get_hidden_state())
        t.actions, t.values, t.actions_log_prob = out["actions"], out["values"], out["log_prob"]
        t.distribution_params = out["params"]
        t.observations = obs
        return t.actions

    # ---- rsl-rl's interface ------------------------------------------------------------------

    def update(self):
        """Same contract as the installed ``PPO.update``: optimise on the stored rollout, return the
        mean losses (5.x), or the mean losses and the learning rate and policy std (6.x)."""
        self._bind()
        self._advantages.copy_(self.storage.advantages.flatten(0, 1))  # re-allocated by compute_returns
        mini = self._idx.numel()
        indices = torch.randperm(self.num_mini_batches * mini, device=self.device)  # one per update, as rsl-rl
        self._loss_sums.zero_()
        for _ in range(self.num_learning_epochs):
            for i in range(self.num_mini_batches):
                self._idx.copy_(indices[i * mini:(i + 1) * mini])
                self._captured()

        obs = self.storage.observations.flatten(0, 1)
        with buffers_kept_in_place(self._raw_actor, self._raw_critic):
            self.actor.update_normalization(obs)
            self.critic.update_normalization(obs)
        num_updates = self.num_learning_epochs * self.num_mini_batches
        std = self.actor.output_std.mean().view(1)  # 6.x logs it from the update's stats
        *sums, lr, mean_std = torch.cat([self._loss_sums / num_updates, self._lr.view(1), std]).tolist()  # the one host read
        self.learning_rate = lr
        self.storage.clear()
        # 6.x logs the entropy loss (minus the mean entropy) under "entropy", 5.x the mean entropy
        entropy = -sums[2] if RSL_RL_MAJOR >= 6 else sums[2]
        return update_result({"value": sums[0], "surrogate": sums[1], "entropy": entropy},
                             {"Optimizer/learning_rate": lr, "Model/mean_policy_std": mean_std})

    def save(self) -> dict:
        """rsl-rl's checkpoint, with the optimiser state in the portable form plain PPO loads."""
        saved = super().save()
        portable_optimizer_state(saved["optimizer_state_dict"])
        return saved

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        """rsl-rl's load; then the learning rate back into its device tensor and Adam's step counters
        onto the device. The captured graph is dropped: the loaded optimiser state is new memory."""
        out = super().load(loaded_dict, load_cfg, strict)
        self._lr.fill_(float(self.learning_rate))
        self.learning_rate = float(self.learning_rate)
        make_optimizer_capturable(self.optimizer, self.device, lr=self._lr)
        self._captured.reset()
        self._act_in = None  # the act graph is captured again on the next call
        return out
