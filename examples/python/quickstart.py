"""frictionlab from Python: read a shipped recording, identify a friction
law, compare it with the recording by simulation, and plot.

Run from the repository root after `pip install ./python`:

    python examples/python/quickstart.py
"""

import numpy as np

import frictionlab as fl

RIG = "recordings/rig.toml"
REC = "recordings/belt_positive.lvm"

# 1. Read: the raw channels (volts) and, with the rig file, metres and radians.
rec = fl.read(REC, rig=RIG, tare_s=1.0)
print(f"{rec.source}: channels {list(rec.channels)} at {rec.sample_rate_hz:.0f} Hz")

# 2. The conditioned states (filtered, differentiated, back-solved forces).
states = fl.ingest(REC, RIG, tare_s=1.0, belt_speed_m_per_s=0.0333)
print(f"states: {len(states['t'])} samples, {np.mean(states['phase'] == 'stick'):.0%} sticking")

# 3. Identify a friction law with standard errors.
model = fl.identify(REC, RIG, tare_s=1.0, belt_speed_m_per_s=0.0333)
for branch in model.branches:
    se = model.stderr[branch]
    params = ", ".join(
        f"{k} = {v:.4g} " + (f"± {se[k]:.2g}" if se.get(k) else "(fixed)")
        for k, v in model.params[branch].items()
    )
    print(f"{branch} branch ({model.forms[branch]}): {params}")
model.save("/tmp/frictionlab-quickstart-model.json")

# 4. Simulate it on the rig from the measured state and compare.
result = fl.compare(model, REC, RIG, out_dir="/tmp/frictionlab-quickstart-report")
print(f"verdict: {result['verdict']}; report: /tmp/frictionlab-quickstart-report/report.html")

# 5. Plot, if matplotlib is there.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("(matplotlib is not installed: no plot)")
else:
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6))
    s = result["series"]
    a.plot(s["t"], s["x_measured"] * 1e3, label="measured")
    a.plot(s["t"], s["x_resync"] * 1e3, label="simulated, resynchronised")
    a.set_xlabel("t (s)")
    a.set_ylabel("x (mm)")
    a.legend()
    slip = states["phase"] != "stick"
    b.plot(states["v_rel"][slip], states["friction"][slip], ".", ms=1, label="back-solved")
    v = np.linspace(max(1e-4, states["v_rel"][slip].min()), states["v_rel"][slip].max(), 200)
    b.plot(v, model.curve(v), label="fitted law")
    b.set_xlabel("v_rel (m/s)")
    b.set_ylabel("friction (N)")
    b.legend()
    fig.tight_layout()
    fig.savefig("/tmp/frictionlab-quickstart.png", dpi=100)
    print("plot: /tmp/frictionlab-quickstart.png")
