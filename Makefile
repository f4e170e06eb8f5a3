# `make test` and `make demo` bootstrap .venv once; the stamp is rebuilt only when
# pyproject.toml or constraints.txt (the pinned simulator, planner and numerics) changes.
PYTHON ?= $(shell command -v python3.12 || echo $(HOME)/.pyenv/versions/3.12.1/bin/python)
VENV := .venv
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE := 1
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: venv test demo bench results probe probe-v6 probe-v7 probe-v8 probe-v9 probe-v10 probe-v11 probe-v12 probe-v13 probe-v14 probe-v15 probe-v16 probe-v17 probe-v18 probe-v19 probe-v20 probe-v21 probe-v22 probe-v23 probe-v25 probe-v26 probe-v27 probe-v28 probe-v29 probe-v30 probe-v31 probe-v32 probe-v33 probe-v34 probe-v35 probe-v36 probe-v37 probe-v38 probe-v39 probe-v40 probe-v41 probe-v42 walls-view probe-v43 machine-check probe-v44 failures probe-v45 probe-v46 probe-v47 probe-v48 contacts probe-v49 probe-v50 probe-v51 probe-v52 probe-v53 probe-v54 probe-v55 results-v5 lint clean

$(STAMP): pyproject.toml constraints.txt
	@test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -c constraints.txt -e '.[dev]'
	@touch $(STAMP)

venv: $(STAMP)

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q --durations=15

demo: $(STAMP)
	$(VENV)/bin/toolkit demo --out out/demo

bench: $(STAMP)
	$(VENV)/bin/toolkit bench

# Results study v6 on the shipped policy's recipe (probe v34's: 800 demo flights, BC over
# 24000 steps) with every arm: about 270 min on 2 cores in fp32, so it spans sessions,
# resuming where it stopped, on a fresh machine too, from the records in docs/study-v6/.
# Writes docs/results.md, titled "in progress" until every unit is in. `--docs-only`
# rewrites it from the records without training.
results: $(STAMP)
	$(VENV)/bin/python -m experiments.study

# Study v5, the previous shipped recipe (200 demo flights), with the probe list:
# docs/results-v5.md from docs/study-v5/. Study v4's: --scale v4 (docs/study-v4/).
results-v5: $(STAMP)
	$(VENV)/bin/python -m experiments.study --scale v5

# Probe v5 on study v3's seed-0 chain (out/probe-v5, about 90 min; resumes): more DAgger
# flights, or more updates? docs/probe_v5.md. (probe_v3 needs study v2's runs.)
probe: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v5

# Probe v6 in the same directory (about 55 min after probe v5; resumes): the same chain with
# every `cylinders` training scene a `forest` scene. docs/probe_v6.md.
probe-v6: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v6

# Probe v7 (out/probe-v7, about 110 min; resumes): today's BC against the shipped policy:
# family, steps, labels and rate schedule, one at a time. docs/probe_v7.md.
probe-v7: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v7

# Probe v8 in the same directory (about 100 min after probe v7; resumes): study v3's DAgger
# rounds and fine-tune from probe v7's 6000-step BC. docs/probe_v8.md.
probe-v8: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v8

# Probe v9 (out/probe-v9, about 115 min; resumes): label consistency with taut expert plans,
# probe v7's 6000-step BC recipes and probe v8's DAgger rounds on their labels. docs/probe_v9.md.
probe-v9: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v9

# Probe v10 (out/probe-v10, about 115 min; resumes): probe v9's velocity-free BC on four
# times the training flights, and on labels from an expert with a 0.35 m margin. docs/probe_v10.md.
probe-v10: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v10

# Probe v11 (out/probe-v11, about 105 min; resumes, taking probe v10's wide demos and BC from
# out/probe-v10 where they are there): DAgger relabelled by the 0.35 m expert. docs/probe_v11.md.
probe-v11: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v11

# Probe v12 (out/probe-v12, about 115 min; resumes): more DAgger rounds from the shipped
# policy at round 1's radius or a growing one, on one family or two. docs/probe_v12.md.
probe-v12: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v12

# Probe v13 (out/probe-v13, about 85 min; resumes): BC at 12000 steps on the wide demos, then
# the shipped policy's DAgger round 1 from it. docs/probe_v13.md.
probe-v13: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v13

# Probe v14 (out/probe-v14, about 65 min; resumes): probe v10's BC with camera augmentation,
# then the shipped policy's DAgger round 1 from it. docs/probe_v14.md.
probe-v14: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v14

# Probe v15 (out/probe-v15, about 60 min; resumes): probe v10's BC on the wide demos plus
# 100 `forest` flights, then the shipped policy's DAgger round 1 from it. docs/probe_v15.md.
probe-v15: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v15

# Probe v16 (out/probe-v16, about 95 min; resumes): probe v10's BC with an auxiliary depth
# head, then the shipped policy's DAgger round 1 from it. docs/probe_v16.md.
probe-v16: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v16

# Probe v17 (out/probe-v17, about 120 min; resumes): the shipped policy's DAgger round 1 at a
# third of the rate, at half the updates and rerun as it is, from probe v14's and v16's BCs.
probe-v17: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v17

# Probe v18 (out/probe-v18, about 65 min; resumes): probe v10's BC and the shipped policy's
# DAgger round 1 with --no-gru (frames as channels), BC seeds 0 and 1. docs/probe_v18.md.
probe-v18: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v18

# Probe v19 (out/probe-v19, about 20 min; resumes): the shipped policy and the straight line
# on 60 scenes per suite row, the 20 every probe saw and 40 fresh ones. docs/probe_v19.md.
probe-v19: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v19

# Probe v20 (out/probe-v20, about 45 min per seed; resumes): probe v10's BC and the shipped
# policy's DAgger round 1 with --modes 3 (action hypotheses), BC seeds 0 and 1.
# docs/probe_v20.md.
probe-v20: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v20

# Probe v21 (out/probe-v21, about 50 min per seed; resumes): probe v10's BC and the shipped
# policy's DAgger round 1 with --dodge-weight 8 (steering labels weighed up), BC seeds 0
# and 1. docs/probe_v21.md.
probe-v21: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v21

# Probe v22 (out/probe-v22, about 30 min; resumes; no training): the shipped policy through
# toolkit steer at gains 1.5 and 2, on probe v19's 60 scenes per row. docs/probe_v22.md.
probe-v22: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v22

# Probe v23 (out/probe-v23, about 50 min per seed; resumes): probe v10's BC and the shipped
# policy's DAgger round 1 on labels from the 0.5 m expert (demos collected again, relabels
# at 0.5 m), BC seeds 0 and 1. docs/probe_v23.md.
probe-v23: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v23

# Probe v25 (out/probe-v25, about 35 min; resumes): the shipped recipe (probe v10's BC, then
# the shipped policy's DAgger round 1), flags unchanged, trained with channels-last conv
# weights, BC seed 0 (`--seeds 0 1` adds seed 1, as its docs ran). docs/probe_v25.md.
probe-v25: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v25

# Probe v26 (out/probe-v26, about 35 min per seed; resumes): the shipped recipe with BC and
# DAgger's retraining on mirrored samples (`--mirror`), BC seed 0 (`--seeds 0 1` adds seed 1).
# docs/probe_v26.md.
probe-v26: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v26

# Probe v27 (out/probe-v27, about 15 min; no training): probe v26's seed-1 round 1 on 60
# scenes per suite row, 20 seen and 40 fresh, beside probe v19's. Needs probe v26's seed 1.
# docs/probe_v27.md.
probe-v27: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v27

# Probe v28 (out/probe-v28, about 25 min per DDPG seed; resumes): the study's `ours` step
# (critic warm-start, then DDPG fine-tune) from the shipped policy on seeds 0 and 1, each
# fine-tuned policy on 60 scenes per suite row beside probe v19's. docs/probe_v28.md.
probe-v28: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v28

# Probe v29 (in out/probe-v28, about 26 min per DDPG seed; resumes): probe v28's fine-tune
# four times as long with the anchor ten times looser. docs/probe_v29.md.
probe-v29: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v29

# Probe v30 (out/probe-v30, about 50 min; resumes): the shipped recipe on labels from an
# expert that slows near obstacles (`--expert-slow 1.5`), round 1 on 60 scenes per suite
# row beside probe v19's. docs/probe_v30.md.
probe-v30: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v30

# Probe v31 (out/probe-v31, about 40 min; resumes): the shipped recipe, unchanged, on seed 2,
# round 1 on 60 scenes per suite row beside probe v19's. docs/probe_v31.md.
probe-v31: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v31

# Probe v32 (out/probe-v32, about 40 min; resumes): the shipped recipe mirrored (--mirror) on
# seed 2, round 1 on 60 scenes per suite row beside probe v31's. docs/probe_v32.md.
probe-v32: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v32

# Probe v33 (out/probe-v33, about 10 min; no training): the shipped policy inside
# `toolkit fence`, on probe v19's 60 scenes per suite row. docs/probe_v33.md.
probe-v33: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v33

# Probe v34 (out/probe-v34, about 90 min; resumes): the shipped BC recipe on 4x the demos
# (800 flights) at 4x the steps (24000), so the same epochs. docs/probe_v34.md.
probe-v34: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v34

# Probe v35 (out/probe-v35, about 95 min past its demos; resumes): probe v34's recipe, the
# shipped policy's, on seeds 1 and 2. docs/probe_v35.md.
probe-v35: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v35

# Probe v36 (out/probe-v36, about 60 min past study v6's BC runs; resumes): study v6's
# DAgger round again on seeds 0-2 with the learner flying fenced. docs/probe_v36.md.
probe-v36: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v36

# Probe v37 (out/probe-v37, about 90 min past study v6's BC runs; resumes): those BC runs
# trained on over 1600 demo flights (800 new), and a seed-0 control. docs/probe_v37.md.
probe-v37: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v37

# Probe v38 (out/probe-v38, about 50 min past study v6's BC runs; resumes): those BC runs
# trained 8000 more steps on their own demos, seeds 0-2. docs/probe_v38.md.
probe-v38: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v38

# Probe v39 (out/probe-v39, about 65 min per seed past study v6's demos; resumes): study v6's
# BC recipe with no early stop. docs/probe_v39.md.
probe-v39: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v39

# Probe v40 (out/probe-v40, about 95 min past probe v38's runs; resumes): DAgger on top of
# the trained-on BC, and both against the shipped recipe on fresh scenes. docs/probe_v40.md.
probe-v40: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v40

# Probe v41 (out/probe-v41, about 15 min past probe v40; resumes): probe v40's picked recipe,
# its three seeds as one `toolkit ensemble`, on fresh scenes. docs/probe_v41.md.
probe-v41: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v41

# Probe v42 (out/probe-v42, about 20 min of demos, then about 30 min per seed; resumes): the
# trained-on BC with 400 `groves` flights added, on fresh scenes. docs/probe_v42.md.
probe-v42: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v42

# Where the walls scenes' gaps lie in the camera's view (seconds; needs probe v40's
# evaluations). docs/walls_view.md.
walls-view: $(STAMP)
	$(VENV)/bin/python -m experiments.walls_view

# Probe v43 (out/probe-v43, about 25 min of demos, then about 25 min per seed; resumes): the
# trained-on BC fine-tuned onto a camera 120 degrees across, on fresh scenes. docs/probe_v43.md.
probe-v43: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v43

# Study v6's straight line, expert and shipped policy flown again on this CPU and compared
# episode by episode with the study's records (about 5 min). docs/machine_check.md.
machine-check: $(STAMP)
	$(VENV)/bin/python -m experiments.machine_check

# Probe v44 (out/probe-v44, about 25 min of demos, then about 35 min per seed; resumes): the
# trained-on BC's recipe under bf16 autocast against fp32, on fresh scenes. docs/probe_v44.md.
probe-v44: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v44

# Where the shipped policy's failed flights end: the ceiling, a side, an obstacle, out of
# time (about 6 min). docs/failures.md.
failures: $(STAMP)
	$(VENV)/bin/python -m experiments.failures

# Probe v45 (out/probe-v45, about 10 min of demos, then about 50 min per seed with probe
# v44's control; resumes): 400 training flights with starts and goals 1-4 m up.
# docs/probe_v45.md.
probe-v45: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v45

# Probe v46 (out/probe-v46, about 15 min per seed once probe v44's runs are in
# out/probe-v44): a third training cycle, 8000 more steps on study v6's 800 flights, beside
# probe v44's bc-bf16. Writes docs/probe_v46.md.
probe-v46: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v46

# Probe v47 (out/probe-v47, about 10 min of depth demos, then about 25 min per seed): probe
# v44's recipe on depth frames beside its gray bc-bf16. Writes docs/probe_v47.md.
probe-v47: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v47

# Probe v48 (out/probe-v48, about 45 min per seed): probe v44's recipe with a wider frame CNN
# (--channels 16,32,64,128) beside its bc-bf16. Writes docs/probe_v48.md.
probe-v48: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v48

# Where the hit obstacle lay at each collision of probe v44's bc-bf16 and the shipped policy's
# failures run (about a minute, reads their evaluations). Writes docs/contacts.md.
contacts: $(STAMP)
	$(VENV)/bin/python -m experiments.contacts

# Probe v49 (out/probe-v49, about 20 min per seed past probe v44's runs): probe v44's second
# cycle with --augment beside its bc-bf16. Writes docs/probe_v49.md.
probe-v49: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v49

# Probe v50 (out/probe-v50, about 20 min per seed past probe v44's runs): probe v44's second
# cycle under --loss l1 beside its bc-bf16. Writes docs/probe_v50.md.
probe-v50: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v50

# Probe v51 (out/probe-v51, about 10 min of demos, then about 20 min per seed past probe v44's
# runs): 400 more flights under DART noise 0.3 in probe v44's second cycle. Writes
# docs/probe_v51.md.
probe-v51: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v51

# Probe v52 (out/probe-v52, about 35 min per seed past probe v44's runs): probe v44's recipe
# under --loss l1 in both cycles beside its bc-bf16. Writes docs/probe_v52.md.
probe-v52: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v52

# Probe v53 (out/probe-v53, about 17 min of demos, then about 60 min per seed): probe v40's
# bc-more recipe on study v6's flights re-flown with --yaw velocity, the camera turning
# toward the commanded velocity, beside bc-more. Writes docs/probe_v53.md.
probe-v53: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v53

# Probe v54 (out/probe-v54, about 17 min of demos, then about 60 min per seed): probe v53's
# recipe with the actor's state and action in the velocity frame (--frame velocity), beside
# bc-more and bc-yaw. Writes docs/probe_v54.md.
probe-v54: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v54

# Probe v55 (out/probe-v55, about 20 min per seed past probes v44's and v51's runs): probe
# v51's noisier flights and probe v50's L1 loss together in probe v44's second cycle.
# Writes docs/probe_v55.md.
probe-v55: $(STAMP)
	$(VENV)/bin/python -m experiments.probe_v55

lint: $(STAMP)
	$(VENV)/bin/ruff check toolkit tests experiments
	$(VENV)/bin/ruff format --check toolkit tests experiments

clean:
	rm -rf out .pytest_cache .ruff_cache
