"""Speed against error of Mitsuba 3's path tracer (not part of CI), for the
docs/renderer.md's comparison with bounce on the same CPU cores.

Renders a glTF scene as written by bounce's scene generator (see
cross_check.py, whose scene conversion it reuses) at W×H with each sample
count in SPPS, and prints seconds per image (after a warm-up render that
compiles the kernels) and relMSE against REFERENCE.exr (bounce's reference
of the same view: `bounce reference SCENE --size WxH --spp 4096 --out
REFERENCE.exr`, box-filtered like Mitsuba's film).

    python3 examples/mitsuba/speed.py scenes/cornell_box.gltf 128x96 REFERENCE.exr 1,2,4,8,16,32 [CAMERA]
"""
import sys, time, math, numpy as np
path, size, ref_path, spps = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
cam_index = int(sys.argv[5]) if len(sys.argv) > 5 else 0
w, h = (int(v) for v in size.split('x'))
# cross_check.py builds the scene from argv: path, spp, size, camera.
sys.argv = [sys.argv[0], path, '1', str(w), str(cam_index)]
src = open(__file__.replace('speed.py', 'cross_check.py')).read()
src = src[:src.index('s = mi.load_dict(scene)')]
exec(src)
import mitsuba as mi
scene['sensor']['film']['height'] = h
scene['sensor']['sampler']['sample_count'] = 1
s = mi.load_dict(scene)
ref = np.array(mi.Bitmap(ref_path).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32))
def relmse(img):
    # bounce::metrics::relmse: per channel, epsilon 1e-3.
    return float(np.mean((img - ref) ** 2 / (ref ** 2 + 1e-3)))
mi.render(s, spp=1, seed=99)  # warm-up: kernel compilation
print('| spp | s/image | relMSE |')
print('|---|---|---|')
for spp in (int(v) for v in spps.split(',')):
    t0 = time.perf_counter()
    img = np.array(mi.render(s, spp=spp, seed=spp))
    dt = time.perf_counter() - t0
    print(f'| {spp} | {dt:.3f} | {relmse(img):.4f} |', flush=True)
