"""The benchmark's presets: how much training and which latencies (and pose errors) each one uses.
``latcoop.bench.benchmark`` turns a preset into its steps and runs them."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Preset:
    """How much training and which latencies one benchmark preset uses."""

    detector: list[str]  # trainer overrides for the latency-free detectors
    compensator: list[str]  # trainer overrides for the two-stage compensator training
    test: list[str]  # overrides of every evaluation
    taus: list[int]  # latencies (frames) of the main sweep
    ablation_taus: list[int]  # latencies of the VE/FASE ablation
    kalman_taus: list[int] = field(default_factory=list)  # late + Kalman's latencies (empty: the main sweep's)
    compensators: list[str] = field(default_factory=lambda: ["syncnet", "ve", "fase"])
    fusers: list[str] = field(default_factory=list)  # extra latency-free detectors (issue 4's fuser table)
    distill: bool = False  # also train DiscoNet distilled from the early-fusion detector (needs "early" in fusers)
    pose_stds: list[float] = field(default_factory=list)  # a robustness sweep over these pose-error stds instead
    # A bandwidth trade-off sweep instead (latcoop.bench.bandwidth): link rates, the message
    # settings (encoder overrides), and the fine-tuning each setting's DiscoNet gets
    rates_mbit_s: list[float] = field(default_factory=list)
    messages: list[list[str]] = field(default_factory=list)
    finetune: list[str] = field(default_factory=list)
    # The end-to-end recipe instead (experiment=syncnet_e2e on the DiscoNet, beside its fair baseline:
    # the same fine-tuning with no compensator), swept at ``taus``
    end_to_end: bool = False
    # The object-motion comparison instead (latcoop.bench.objects): BEV flow two-stage and end to
    # end with its bypassed twin, the fine-tuned baseline, late fusion and Kalman, at ``taus``, under
    # random latency, and on the fresh test world
    objects: bool = False


COMMON = ["data=default", "data.batch_size=8", "logger=csv", "test_after_fit=false"]
# The detectors' budget: 2 epochs of the default world, learning rate stepped down after the first.
DETECTOR = ["trainer.max_epochs=2", "model.lr_milestones=[1]", "trainer.limit_val_batches=20"]
# Stage 2 (the compensator on the frozen DiscoNet): 8 short epochs of 50 batches (400 steps), the
# learning rate stepped down for the last two, each followed by a validation whose skill and AP draw
# the learning curve (benchmark.md, stage2_curve.png).
COMPENSATOR = [
    "trainer.max_epochs=8", "trainer.limit_train_batches=50", "trainer.limit_val_batches=6", "model.lr_milestones=[6]",
]


def latency_free(detector: list[str], **extra) -> Preset:
    """A preset that trains detectors only and tests them at tau = 0."""
    return Preset(detector=detector, compensator=[], test=[], taus=[0], ablation_taus=[], compensators=[], **extra)


PRESETS = {
    "full": Preset(
        detector=DETECTOR,
        compensator=COMPENSATOR,
        test=[],
        taus=[0, 1, 3, 5, 7, 10],
        ablation_taus=[1, 5],
        fusers=["early"],  # early fusion under latency: the neighbours' stale raw grids
    ),
    # The fuser comparison at tau = 0 (single, early, late, disconet, v2vnet, attention, DiscoNet + KD);
    # it reuses the single and DiscoNet runs of `full` when they exist (same run folder).
    "fusers": latency_free(DETECTOR, fusers=["early", "v2vnet", "attention"], distill=True),
    # The earlier CPU encoder (collaboration layer at 1/8: 16 x 16 cells of 4 m, about a car's length,
    # one conv per stage, no context after fusion), against today's 1/4 with context blocks.
    "coarse": latency_free([
        *DETECTOR, "encoder.stride=8", "encoder.widths=[8,16,32]", "encoder.convs_per_stage=1", "head.context=0",
    ]),
    # Twice the training (4 epochs): does DiscoNet's gain over the single agent grow with training?
    "long": latency_free(["trainer.max_epochs=4", "model.lr_milestones=[3]", "trainer.limit_val_batches=20"]),
    # Robustness to pose error at tau = 0 and 5 (the full preset's training, reused from its run
    # folder): gaussian pose error of std s m in x and y and s deg in yaw, per agent and frame,
    # on the first 24 test batches (192 ego frames) to keep the 40 evaluations within 45 minutes.
    "robustness": Preset(
        detector=DETECTOR, compensator=COMPENSATOR, test=["trainer.limit_test_batches=24"], taus=[0, 5], ablation_taus=[],
        compensators=["syncnet"], pose_stds=[0.0, 0.2, 0.4, 0.6],
    ),
    # Latency from bandwidth: DiscoNet per message setting (compression c = 0-4 at float32, c = 0 at
    # float16 and int8), each fine-tuned from the full preset's DiscoNet for 150 batches (the loaded
    # parts at lr 1e-4, where that training ended; a fresh bottleneck at 1e-3), tested under
    # channel=bandwidth at link rates from 0.5 to 50 Mbit/s (an uncompressed float32 message is 2.1
    # Mbit; at 50 every setting already meets the one-frame floor of latency), on the first 24 test
    # batches; SyncNet (the full preset's stage 2) on c = 0 and on the best setting.
    "bandwidth": Preset(
        detector=DETECTOR, compensator=COMPENSATOR, test=["trainer.limit_test_batches=24"], taus=[], ablation_taus=[],
        compensators=["syncnet"], rates_mbit_s=[0.5, 1, 2, 5, 10, 20, 50],
        messages=[[f"encoder.compression={c}"] for c in range(5)]
        + [["encoder.compression=0", f"encoder.precision={p}"] for p in ("float16", "int8")],
        finetune=["trainer.max_epochs=1", "trainer.limit_train_batches=150", "trainer.limit_val_batches=20",
                  "model.init_lr_scale=0.1"],
    ),
    # The recipe that meets the 60 % target at tau = 5 (experiment=syncnet_e2e: SyncNet around the
    # one-pass estimator, fuser and head fine-tuned, 1200 steps on two processes) on the full preset's
    # DiscoNet (reused from its run folder), and DiscoNet fine-tuned the same way without a compensator.
    "e2e": Preset(detector=DETECTOR, compensator=[], test=[], taus=[0, 1, 3, 5, 7, 10], ablation_taus=[], compensators=[],
                  end_to_end=True),
    # Objects moved (bev_flow): on the full preset's DiscoNet and single-agent detector (reused)
    "objects": Preset(detector=DETECTOR, compensator=[], test=[], taus=[0, 1, 3, 5, 10], ablation_taus=[], compensators=[],
                      objects=True),
    "quick": Preset(
        detector=["trainer.max_epochs=1", "trainer.limit_train_batches=40", "trainer.limit_val_batches=4"],
        compensator=["trainer.max_epochs=1", "trainer.limit_train_batches=15", "trainer.limit_val_batches=2"],
        test=["trainer.limit_test_batches=12"],
        taus=[0, 2, 5],
        ablation_taus=[5],
    ),
}
