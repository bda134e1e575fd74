# onnxruntime on the inputs tract runs on, one run per line read: `awda-run bench` starts
# this with its python and asks for each run between two of tract's, so both runtimes are
# timed over the same stretch of the machine's time. The output of the last run goes to a file.
import json, sys, time
import numpy as np, onnxruntime as ort
model, demo_f, obs_f, threads, out_f = sys.argv[1:6]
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
print(json.dumps({"onnxruntime": ort.__version__}), flush=True)
for _ in sys.stdin:
    t = time.perf_counter()
    out = s.run(["waypoints"], feed)[0]
    print((time.perf_counter() - t) * 1e6, flush=True)
out.astype("<f4").tofile(out_f)
