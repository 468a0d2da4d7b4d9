"""Cross-check of bounce's reference against Mitsuba 3 (not part of CI).

Renders a glTF scene as written by bounce's scene generator (triangle soup,
node translation/rotation only, Lambertian RGB albedo, RGB emission) with
Mitsuba's path tracer and prints its mean, for comparison with
`bounce reference SCENE --size NxN --spp S --out F.exr`.

    pip install mitsuba numpy && apt-get install libllvm19   # the LLVM variant
    python3 examples/mitsuba/cross_check.py scenes/cornell_box.gltf SPP SIZE [CAMERA]

Writes its image to /tmp/mi/mitsuba.npy and its meshes to /tmp/mi/.
"""
import os
os.makedirs('/tmp/mi', exist_ok=True)
import json, base64, struct, sys, numpy as np, math
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
path = sys.argv[1]; spp = int(sys.argv[2]); size = int(sys.argv[3]); cam_index = int(sys.argv[4]) if len(sys.argv) > 4 else 0
g = json.load(open(path))
buf = base64.b64decode(g['buffers'][0]['uri'].split(',')[1])
def acc(i):
    a = g['accessors'][i]; v = g['bufferViews'][a['bufferView']]
    off = v.get('byteOffset', 0) + a.get('byteOffset', 0)
    n = {'VEC3': 3, 'SCALAR': 1}[a['type']]
    return np.frombuffer(buf, dtype=np.float32, count=a['count'] * n, offset=off).reshape(-1, n)
def quat_mat(q):
    x, y, z, w = q
    return np.array([[1-2*(y*y+z*z), 2*(x*y-z*w), 2*(x*z+y*w)], [2*(x*y+z*w), 1-2*(x*x+z*z), 2*(y*z-x*w)], [2*(x*z-y*w), 2*(y*z+x*w), 1-2*(x*x+y*y)]])
shapes = {}
cams = []
for ni, node in enumerate(g['nodes']):
    T = np.array(node.get('translation', [0, 0, 0]), dtype=np.float64)
    R = quat_mat(node.get('rotation', [0, 0, 0, 1]))
    if 'mesh' in node:
        for p in g['meshes'][node['mesh']]['primitives']:
            pos = acc(p['attributes']['POSITION']).astype(np.float64) @ R.T + T
            m = g['materials'][p['material']]
            alb = m['pbrMetallicRoughness']['baseColorFactor'][:3]
            em = np.array(m.get('emissiveFactor', [0, 0, 0])) * m.get('extensions', {}).get('KHR_materials_emissive_strength', {}).get('emissiveStrength', 1.0)
            n = len(pos)
            fn = f'/tmp/mi/mesh_{ni}_{len(shapes)}.ply'
            with open(fn, 'w') as f:
                f.write(f'ply\nformat ascii 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nelement face {n//3}\nproperty list uchar int vertex_indices\nend_header\n')
                for v in pos: f.write(f'{v[0]:.9g} {v[1]:.9g} {v[2]:.9g}\n')
                for t in range(n // 3): f.write(f'3 {3*t} {3*t+1} {3*t+2}\n')
            d = {'type': 'ply', 'filename': fn, 'face_normals': True, 'bsdf': {'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': list(alb)}}}
            if em.max() > 0: d['emitter'] = {'type': 'area', 'radiance': {'type': 'rgb', 'value': list(em)}}
            shapes[f's{len(shapes)}'] = d
    if 'camera' in node:
        c = g['cameras'][node['camera']]['perspective']
        fwd = R @ np.array([0, 0, -1.0]); up = R @ np.array([0, 1.0, 0])
        cams.append((T, fwd, up, c['yfov']))
T, fwd, up, yfov = cams[cam_index]
scene = {'type': 'scene', 'integrator': {'type': 'path', 'max_depth': -1},
         'sensor': {'type': 'perspective', 'fov': math.degrees(yfov), 'fov_axis': 'y',
                    'to_world': mi.ScalarTransform4f().look_at(origin=list(T), target=list(T + fwd), up=list(up)),
                    'film': {'type': 'hdrfilm', 'width': size, 'height': size, 'rfilter': {'type': 'box'}, 'pixel_format': 'rgb'},
                    'sampler': {'type': 'independent', 'sample_count': spp}}, **shapes}
s = mi.load_dict(scene)
img = np.array(mi.render(s, spp=spp))
print('mitsuba mean', img.mean(), 'rgb', img.reshape(-1, 3).mean(0))
np.save('/tmp/mi/mitsuba.npy', img)
