# onnxruntime on the inputs tract ran on: `awda-run bench` runs this with its python.
import json, sys, time
import numpy as np, onnxruntime as ort
model, demo_f, obs_f, threads, runs, out_f = sys.argv[1:7]
o = ort.SessionOptions()
o.intra_op_num_threads = int(threads)
o.inter_op_num_threads = 1
o.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
s = ort.InferenceSession(model, o, providers=["CPUExecutionProvider"])
shapes = {i.name: i.shape for i in s.get_inputs()}
feed = {"demo": np.fromfile(demo_f, np.uint8).reshape(shapes["demo"]),
        "obs": np.fromfile(obs_f, np.uint8).reshape(shapes["obs"])}
for _ in range(3):
    out = s.run(["waypoints"], feed)[0]
ts = []
for _ in range(int(runs)):
    t = time.perf_counter(); out = s.run(["waypoints"], feed)[0]; ts.append((time.perf_counter() - t) * 1e6)
out.astype("<f4").tofile(out_f)
ts.sort()
print(json.dumps({"n": len(ts), "p50_us": ts[len(ts) // 2], "p99_us": ts[min(len(ts) - 1, round((len(ts) - 1) * 0.99))],
                  "mean_us": sum(ts) / len(ts), "onnxruntime": ort.__version__}))
