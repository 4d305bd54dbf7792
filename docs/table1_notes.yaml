# What docs/table1.md says of each column beyond what its evaluation records: how the run
# started, what else was tried, what the numbers do and do not show. Each entry is one column's
# (robot-rl table1 --notes; its text is joined into one line under the table). The table:
#
#   robot-rl table1 baseline=docs/device/eval_baseline_stones2469_h100_4096.json:baseline_stones
#     no_momentum=docs/device/eval_no_momentum4168_h100_4096.json:no_momentum
#     no_momentum=docs/device/eval_no_momentum_seed1_4168_h100_4096.json:no_momentum
#     fixed_T=docs/device/eval_fixed_T4270_h200_4096.json:fixed_T
#     fixed_T/slow_noise_ramp=docs/device/eval_fixed_T_slow_ramp4224_h200_4096.json:fixed_T_slow_ramp
#     proposed=docs/device/eval_finetune5981_h100_4096.json:proposed
#     proposed=docs/device/eval_proposed_seed1_5981_h100_4096.json:proposed_seed1
#     --ppo-iterations baseline=4360 fixed_T/slow_noise_ramp=7976 --notes docs/table1_notes.yaml --out docs/table1.md

baseline: >-
  Trained in two plain runs on one NVIDIA H100 80GB HBM3 at commit 220bcd4 on 2026-12-14:
  `configs/baseline_flat.yaml` 1890 iterations (515 s, 361k env steps/s), then
  `configs/baseline_stones.yaml` (flat stepping stones only, as in the paper; it reached the
  curriculum's top level) from its last checkpoint for 2470 iterations over two calls (615 s,
  394-397k env steps/s); the same run at iteration 1581 scored 1.000 / 1.000 / 0.001 / 0.000
  (`docs/device/eval_baseline_stones1581_h100_4096.json`).

no_momentum: >-
  Two training seeds of the same recipe, their 4096 worlds per case pooled. Seed 42 (2026-12-14/17)
  was finetuned from the distilled student in three calls that the record keeps (NVIDIA H200 0 ->
  622, evaluated 0.981 / 0.001 / 0.582 / 0.000, `docs/device/eval_no_momentum621_h200_4096.json`;
  NVIDIA H100 622 -> 2416 and 2416 -> 4169) and one it does not: in the fifteenth session 622 ->
  1006 on the H200, evaluated 1.000 / 0.213 / 0.995 / 0.014
  (`docs/device/eval_no_momentum1005_h200_4096.json`), whose checkpoint was lost to a pipeline bug
  (fixed in 2daf3b3), so the sixteenth session trained on from 621 again. Seed 1 (2026-12-23,
  `runs/no_momentum_seed1_s49/`) got 3006 teacher, 153 distillation and 4169 finetune iterations,
  all at 4096 worlds on one H100 (at 3790 finetune iterations, the forty-eighth session's end, it
  scored 1.000 / 1.000 / 1.000 / 0.997, `docs/device/eval_no_momentum_seed1_3789_h100_4096.json`);
  its teacher's second call is recorded as `8d510b4+dirty` because it was made without
  `ROBOT_RL_COMMIT` (the code was 8d510b4's). The distillations got 129 and 153
  iterations (the proposed policies' 562, mostly on 32 CPU worlds, and 154), the finetunes 4169 each
  (theirs 5982 each). Pooled, the column scores within 0.006 of the proposed column in every
  case, above it on height-varying stones; the seed-1 pair (same training seed, both one stone per
  step) differs by one world on height-varying mid and twelve on high (4095 and 4090 against 4096
  and 4078). The paper's gap on height-varying high (0.941 against 0.972) is not reproduced at
  these budgets (`docs/training.md`). Off the table, under pushes twice the trained size every 2-4
  s, the proposed column leads in all four cases, pooled 0.443 / 0.359 / 0.378 / 0.261 against
  0.368 / 0.286 / 0.324 / 0.220 (`docs/device/eval_pushes_strong_by_variant_h100_8192.md`).

fixed_T: >-
  Its student steps in place: 3942 of the 4096 flat-mid episodes end `stalled` (3103-3667 in the
  other three cases, the rest off the course or fallen), 0.34 m walked on average there. The paper's
  column (1 / 1 / 0.999 / 0.879) is not reproduced. Of six fixed-T teacher runs two learned their
  courses, where both proposed teachers (training seeds 42 and 1, `runs/proposed_seed1_s45/`) and
  both no-momentum ones (seeds 42 and 1, `runs/no_momentum_seed1_s49/`) did: training seed 42
  (2026-12-14; its first pipeline, 1805 teacher iterations, scored 0 / 0 / 0 / 0 at 34 % of the
  budget, `docs/device/eval_fixed_T1044_h100_4096.json`; trained on to 4042 its completion never
  passed 0.43), seed 1 (0.98 from ~2600 on, walking one stone per step, in a run whose checkpoint
  was lost; trained again, it peaked at 0.26, `runs/fixed_T_seed1_s40/`), seed 2 (peaked at 0.34,
  `runs/fixed_T_seed2_s41/`) and two forks of the seed-2 teacher's iteration-1646 plateau under
  seeds 3 (stayed on it) and 4, this column's teacher (0.96-0.97 from 3550 on), whose last 291
  iterations ran on an H100 at commit dfdd5ee. Its distillation cloned worse than the no-momentum
  one (behaviour-cloning loss 0.061 against 0.021) though the student's inputs predict the step
  phase and the teacher's action about as well as the teacher's own inputs do
  (`docs/device/privileged_observability_s44_cpu.txt`); the finetune's course completion fell from
  0.76 to 0.03 as its observation noise rose (`docs/training.md`, `runs/fixed_T_seed4_s44/`). With
  the noise raised over 3000 iterations instead of 600, the same student kept walking: the next
  column.

fixed_T/slow_noise_ramp: >-
  The fixed-T column's recipe with one change in the finetune: its observation noise reaches full
  scale after 3000 iterations instead of 600 (`env.curriculum.policy_noise.params.ramp_steps=72000`;
  the paper gives no schedule). Same start as that column's finetune (the seed-4 pipeline's
  distilled student with its teacher's critic, `runs/fixed_T_seed4_s44/`), same config and training
  seed, one plain run: 1584 iterations on an NVIDIA H100 80GB HBM3 (commit 9e5c1c9, 2026-12-23, 460
  s), then 2641 on an NVIDIA H200 (commit dcef460, 2026-12-24, 688 s), 4225 finetune iterations in
  all against the column's 4271 (the last call's budget stopped it 46 short); its PPO iterations
  count the 3751 of the shared teacher. Its course completion in training stayed at 0.56-0.72
  (250-iteration windows) while the curriculum reached the top level (8.99 from iteration 3500) at
  full noise from 3000, where the 600-iteration ramp's fell to 0.03 below level 1
  (`runs/fixed_T_slow_ramp_s50/`, `docs/figures/finetune_fixed_T_slow_ramp_s50.png`). One iteration
  earlier, `model_4223.pt` scored 0.999 / 0.999 / 0.939 / 0.975 on the same courses
  (`docs/device/eval_fixed_T_slow_ramp4223_h200_4096.json`): one PPO update moved height-varying mid
  by 60 worlds. Its height-varying failures: on mid 142 of 189 stalled, the rest CoM below the
  feet; on high 46 of 105 CoM below the feet, 26 stalled, the rest off the course or on the torso.
  It is within 5 worlds of the paper's fixed-T column on flat stones, passes it on height-varying
  high (0.974 against 0.879) and falls short on mid (0.954 against 0.999). The other columns were
  not trained with this ramp. Shipped as `policies/g1_stones_fixed_T_slow_ramp/`.

proposed: >-
  Two training seeds of the same recipe, their 4096 worlds per case pooled: seed 42 (2026-12-13,
  `policies/g1_stones_student_finetuned/`; it misses the paper's height-varying mid by 56 worlds, 45
  of them stalled) and seed 1 (2026-12-22/23, `policies/g1_stones_student_finetuned_seed1/`,
  `runs/proposed_seed1_s47/`), which meets the paper's column in all four cases. Both finetunes got
  5982 iterations. Seed 1's teacher, left open over three calls, trained 4505 iterations (it passed
  the 0.8 completion gate near 1500); its distillation got 154 iterations on the GPU where seed 42's
  got 562, mostly on 32 CPU worlds. Off the table, on stairs down at d = 1.0 (same protocol, 4096
  worlds): seed 1 1.000, seed 42 0.438 (`docs/training.md`).
