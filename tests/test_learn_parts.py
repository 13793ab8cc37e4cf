"""Encoding, symmetric rotation loss, set loss and a few training steps, refinement."""
import numpy as np
import pytest
import torch

from sdfcore import primitives as prims
from sdfcore.learn import encoding
from sdfcore.learn.losses import rotation_loss, symmetry_table
from sdfcore.scene import euler_from_matrix, euler_matrix


def test_euler_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        e = rng.uniform(-180, 180, 3)
        e[0] = rng.uniform(-89, 89)
        m = euler_matrix(e)
        assert np.allclose(euler_matrix(euler_from_matrix(m)), m, atol=1e-9)


def test_sixd_round_trip():
    m = euler_matrix((30.0, -50.0, 120.0))
    six = np.concatenate([m[:, 0], m[:, 1]]) * 3.0          # scale does not matter
    assert np.allclose(encoding.sixd_to_matrix_np(six), m, atol=1e-9)


def _rot(index, r_pred, r_gt):
    types = prims.DATASET_SHAPES
    t = torch.tensor([types.index(index)])
    return float(rotation_loss(torch.tensor(r_pred, dtype=torch.float32)[None],
                               torch.tensor(r_gt, dtype=torch.float32)[None], t,
                               symmetry_table(types))[0])


def test_rotation_loss_respects_symmetry():
    box, cyl, frustum, sphere = (prims.BY_NAME[n].index for n in ("box", "cylinder", "frustum", "sphere"))
    a = euler_matrix((20.0, 40.0, 10.0))
    quarter = euler_matrix((90.0, 0.0, 0.0))
    spin_y = euler_matrix((0.0, 73.0, 0.0))
    flip = euler_matrix((180.0, 0.0, 0.0))
    assert _rot(box, a @ quarter, a) == pytest.approx(0.0, abs=1e-5)       # cube group
    assert _rot(cyl, a @ spin_y, a) == pytest.approx(0.0, abs=1e-5)        # about its axis
    assert _rot(cyl, a @ flip, a) == pytest.approx(0.0, abs=1e-5)          # end for end
    assert _rot(frustum, a @ flip, a) == pytest.approx(2.0, abs=1e-4)      # a frustum is not
    assert _rot(sphere, quarter, a) == 0.0
    assert _rot(box, a @ euler_matrix((30.0, 0.0, 0.0)), a) > 0.05


def test_dims_normalisation_round_trip():
    for index in prims.DATASET_SHAPES:
        p = prims.get(index)
        dims = p.defaults()
        for s in p.slots:
            if s.gen:
                dims[s.index] = 0.3 * s.gen[0] + 0.7 * s.gen[1]
        n, mask = encoding.normalise_dims(index, dims)
        assert np.allclose(encoding.denormalise_dims(index, n), dims, atol=1e-6)


def test_centroid_targets_lie_in_the_generator_cube_and_round_trip():
    from sdfcore.dataset import DatasetOptions, sample_scene
    types = prims.DATASET_SHAPES
    opts = DatasetOptions(seed=11, size=300, shapes=tuple(prims.BY_NAME[n].index for n in
                                                          ("cone", "pyramid", "roundcone", "box")))
    far = 0
    for k in range(300):
        scene = sample_scene(opts, k)
        for t, shape in zip(encoding.scene_targets(scene, types, centroid=True), scene.shapes):
            assert np.all(np.abs(t["pos"]) <= 1.0 + 1e-3)       # the generator's centre cube
            far += np.abs(shape.position).max() > 1.5
            six = np.concatenate([t["rot"][:, 0], t["rot"][:, 1]])
            back = encoding.slot_to_shape(types, t["type"], t["op"], t["pos"], six, t["dims"],
                                          t["rgb"], 0.0, centroid=True)
            assert np.allclose(back.position, shape.position, atol=2e-3)
    assert far > 100          # origins of cones and pyramids are often far from the middle


@pytest.fixture(scope="module")
def small_set(gl_ctx):
    from sdfcore.dataset import DatasetOptions
    from sdfcore.learn.data import make_set
    return make_set(DatasetOptions(seed=424242, max_shapes=3), 32)


def test_a_few_training_steps_reduce_the_loss(small_set):
    from sdfcore.learn.cnn import ModelConfig, SlotCNN
    from sdfcore.learn.losses import set_loss
    from sdfcore.learn.train import batch_tensors, targets_for
    torch.manual_seed(0)
    types = prims.DATASET_SHAPES
    model = SlotCNN(ModelConfig(types=types))
    targets = targets_for(small_set["scenes"], types)
    idx = np.arange(len(targets))
    x, d = batch_tensors(small_set["crops"], small_set["descriptors"], idx)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    losses = []
    for _ in range(25):
        loss, _ = set_loss(model.split(model(x, d)), [targets[i] for i in idx], types)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.7 * losses[0]


def test_shape_visibility_drops_shapes_the_image_cannot_show(gl_ctx):
    from sdfcore.learn.data import shape_visibility
    from sdfcore.learn.decode import dataset_look
    from sdfcore.learn.encoding import scene_targets
    from sdfcore.scene import Op, Scene, Shape
    sphere, box = (prims.BY_NAME[n].index for n in ("sphere", "box"))
    base = Shape.of(sphere, slots={"a": 1.0}, rgb=(1.0, 0.2, 0.2))
    miss = Shape.of(box, op=Op.SUBTRACT, position=(0.0, 3.0, 0.0), rgb=(0.2, 0.2, 1.0))
    cut = Shape.of(box, op=Op.SUBTRACT, position=(0.8, 0.8, -0.8), rgb=(0.2, 0.2, 1.0))
    inside = Shape.of(box, slots={"a": 0.3, "b": 0.3, "c": 0.3}, rgb=(0.2, 1.0, 0.2))
    beside = miss.copy(op=Op.UNION, position=(-2.0, 0.0, 0.0))
    scenes = [dataset_look(Scene(shapes=s)) for s in
              ([base, miss], [base, cut], [base, inside], [inside, beside])]
    seen = shape_visibility(scenes)
    assert [list(map(bool, v)) for v in seen] == [[True, False], [True, True], [True, False],
                                                  [True, True]]
    types = prims.DATASET_SHAPES
    t = scene_targets(scenes[0], types, seen[0])
    assert len(t) == 1 and t[0]["type"] == types.index(sphere)
    assert len(scene_targets(scenes[0], types)) == 2


def test_config_extra_sets_are_checked(tmp_path):
    import json
    from sdfcore.learn.train import load_config
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"extra_sets": [{"seed": 4, "images": 10, "max_shapes": 1}],
                                "shown_only": True}))
    cfg = load_config(path)
    assert cfg.extra_sets[0]["max_shapes"] == 1 and cfg.shown_only
    assert cfg.dataset_options(4, max_shapes=1).max_shapes == 1
    path.write_text(json.dumps({"extra_sets": [{"images": 10}]}))
    with pytest.raises(ValueError, match="seed"):
        load_config(path)


def test_train_writes_weights_and_resumes(tmp_path, gl_ctx):
    from sdfcore.learn.model_io import load_model
    from sdfcore.learn.train import TrainConfig, train
    cfg = TrainConfig(train_images=24, val_images=8, steps=3, batch=8, checkpoint_every=3,
                      log_every=1, shown_only=True, render_size=128,
                      extra_sets=({"seed": 5, "images": 8, "max_shapes": 1},))
    res = train(cfg, tmp_path)
    assert res["steps"] == 3 and (tmp_path / "losses.png").stat().st_size > 1000
    assert {p.name for p in tmp_path.glob("*.npz")} == {"data.npz", "data_5.npz", "seen.npz",
                                                        "seen_5.npz"}
    cfg.steps = 5
    res2 = train(cfg, tmp_path)               # resumes from the checkpoint at step 3
    assert res2["steps"] == 5 and len([h for h in res2["history"] if "total" in h]) == 5
    model, meta = load_model(res2["weights"])
    assert tuple(model.cfg.types) == prims.DATASET_SHAPES and "train_config" in meta


def test_refinement_improves_a_perturbed_start_and_never_makes_the_fit_worse(small_set, one_thread):
    """Shapes moved by N(0, 0.4) per axis and 20% too large: 30 optimiser steps (a step
    budget, the same fit on any machine and load) cut the score to under 0.6 of the start's
    (measured 0.11, 0.46, 0.17 of it), so a refine that does nothing fails."""
    from sdfcore.learn.refine import Target, _tensors, refine_scene
    from sdfcore.scene import Scene
    rng = np.random.default_rng(3)
    for i in range(3):
        gt = small_set["scenes"][i]
        start = Scene(shapes=[s.copy(position=tuple(np.add(s.position, rng.normal(0, 0.4, 3))),
                                     dims=tuple(np.multiply(s.dims, 1.2))) for s in gt.shapes],
                      camera=gt.camera, light=gt.light, settings=gt.settings)
        crop = small_set["crops"][i].astype(np.float32) / 255
        cmask = small_set["crop_masks"][i].astype(np.float32) / 255
        win = small_set["windows"][i]
        size = small_set["full"].shape[1:3]
        target = Target(crop, cmask, win, size, gt.camera, gt.light.direction)
        before = target.score(_tensors(start))
        out, rep = refine_scene(start, crop, cmask, win, size, 0.0, steps=30)
        after = target.score(_tensors(out))
        assert rep["steps"] == 30 and rep["start_score"] == pytest.approx(before)
        assert rep["score"] == pytest.approx(after)
        assert after <= before + 1e-6                   # never worse ...
        assert after < 0.6 * before, (i, before, after)  # ... and much better
    assert target.score(_tensors(gt)) < 0.2      # the ground truth itself fits well


def _probs(types, ranked):
    """Type probabilities putting `ranked` (index -> prob) first, the rest sharing what is left."""
    p = np.full(len(types), 0.0)
    for index, v in ranked.items():
        p[types.index(index)] = v
    rest = [i for i in range(len(types)) if p[i] == 0]
    p[rest] = (1 - p.sum()) / len(rest)
    return p.tolist()


def test_unsure_choices_offer_the_cnns_next_types_and_keep_the_centroid():
    from sdfcore.learn.choices import discrete_choices, retype
    from sdfcore.scene import Op, Scene, Shape
    types = prims.DATASET_SHAPES
    cone, box, sphere, cyl = (prims.BY_NAME[n].index for n in ("cone", "box", "sphere", "cylinder"))
    shapes = [Shape.of(box, position=(0.0, 0.0, 0.0)),
              Shape.of(cone, op=Op.SUBTRACT, position=(1.0, 0.5, 0.0), rotation=(30.0, 0.0, 20.0))]
    info = [{"type_probs": _probs(types, {box: 0.95}), "op_probs": [1.0, 0.0, 0.0]},
            {"type_probs": _probs(types, {cone: 0.5, sphere: 0.3, cyl: 0.15}),
             "op_probs": [0.3, 0.02, 0.68], "dims_n": [0.5] * 12}]
    ch = discrete_choices(Scene(shapes=shapes), info, types)
    # the sure box gets nothing; the cone its next two types; the subtraction its union
    assert [(c.shape, c.kind) for c in ch] == [(1, "type"), (1, "op")]
    assert ch[0].options == [sphere, cyl] and ch[1].options == [Op.UNION]
    as_sphere = retype(shapes[1], sphere, info[1]["dims_n"])
    c_cone = np.asarray(shapes[1].position) - encoding.centroid_offset(
        cone, shapes[1].dims, euler_matrix(shapes[1].rotation))
    assert np.allclose(as_sphere.position, c_cone, atol=1e-9)      # a sphere's origin is its centroid
    assert as_sphere.op == Op.SUBTRACT and as_sphere.rgb == pytest.approx(shapes[1].rgb)


def test_refinement_takes_the_unsure_alternative_that_explains_the_image(gl_ctx, one_thread):
    from sdfcore.learn.choices import retype
    from sdfcore.learn.data import frame_batch, render_scenes
    from sdfcore.learn.decode import dataset_look
    from sdfcore.learn.refine import Target, _tensors, refine_scene
    from sdfcore.scene import Scene, Shape
    types = prims.DATASET_SHAPES
    sphere, box = prims.BY_NAME["sphere"].index, prims.BY_NAME["box"].index
    gt = dataset_look(Scene(shapes=[Shape.of(sphere, slots={"a": 3.0}, position=(0.3, 0.2, 0.0),
                                             rgb=(0.2, 0.9, 0.3))]))
    colour, mask = render_scenes([gt], 128)
    crops, cmasks, wins, _ = frame_batch(colour, mask)
    dims_n, _ = encoding.normalise_dims(sphere, gt.shapes[0].dims)
    # the CNN's (made-up) answer: a box, but the sphere nearly as likely
    start = Scene(shapes=[retype(gt.shapes[0], box, dims_n)], camera=gt.camera, light=gt.light,
                  settings=gt.settings)
    info = [{"type_probs": _probs(types, {box: 0.5, sphere: 0.4}), "op_probs": [1.0, 0, 0],
             "dims_n": dims_n.tolist()}]
    crop, cmask = crops[0].astype(np.float32) / 255, cmasks[0].astype(np.float32) / 255
    # 40 optimiser steps (8 per candidate in the choice): a step budget, the same on any load
    out, rep = refine_scene(start, crop, cmask, wins[0], (128, 128), 0.0, shape_info=info,
                            types=types, steps=40)
    assert rep["steps"] == 40
    assert rep["choices"] and rep["changed"] == [{"shape": 0, "kind": "type", "to": "Sphere"}]
    assert out.shapes[0].index == sphere
    target = Target(crop, cmask, wins[0], (128, 128), gt.camera, gt.light.direction)
    assert target.score(_tensors(out)) <= rep["start_score"] + 1e-6
    assert target.score(_tensors(out)) < 0.1


def test_depth_pin_scales_the_scene_about_the_camera():
    from sdfcore.learn.refine import _length_mask, _pin_depth, _tensors, centroid_depth
    from sdfcore.scene import Scene, Shape
    cone, box = prims.BY_NAME["cone"].index, prims.BY_NAME["box"].index
    scene = Scene(shapes=[Shape.of(cone, position=(0.5, 1.0, 0.0), rotation=(20.0, 0.0, 40.0)),
                          Shape.of(box, position=(-1.0, 0.0, 1.0))])
    st = _tensors(scene)
    cam = np.asarray(scene.camera.position, float)
    d0 = centroid_depth(st, cam)
    pos0, dims0 = st.position.detach().numpy().copy(), st.dims.detach().numpy().copy()
    _pin_depth(st, cam, 1.1 * d0, _length_mask(st))
    assert centroid_depth(st, cam) == pytest.approx(1.1 * d0, rel=1e-5)
    assert np.allclose(st.position.detach().numpy(), cam + 1.1 * (pos0 - cam), atol=1e-4)
    slope = [sl.index for sl in prims.get(cone).slots if "slope" in sl.label]
    assert slope and np.allclose(st.dims.detach().numpy()[0, slope], dims0[0, slope])  # ratios stay
    assert st.dims[1, 0].item() == pytest.approx(1.1 * dims0[1, 0], rel=1e-5)         # lengths scale


def test_warm_start_copies_every_tensor_that_fits(tmp_path):
    from sdfcore.learn.cnn import ModelConfig, SlotCNN
    from sdfcore.learn.model_io import save_model
    from sdfcore.learn.train import warm_start
    types = prims.DATASET_SHAPES
    torch.manual_seed(0)
    src = SlotCNN(ModelConfig(types=types, width=8, hidden=64))
    save_model(src, tmp_path / "w.safetensors")
    same = SlotCNN(ModelConfig(types=types, width=8, hidden=64))
    n_all = warm_start(same, tmp_path / "w.safetensors")
    assert n_all == len(src.state_dict())
    assert all(torch.equal(a, b) for a, b in zip(src.state_dict().values(), same.state_dict().values()))
    bigger = SlotCNN(ModelConfig(types=types, width=8, hidden=64, input_size=96))   # 3x3 map
    assert warm_start(bigger, tmp_path / "w.safetensors") == n_all     # mlp.1.weight resampled
    assert torch.equal(bigger.features[0][0].weight, src.features[0][0].weight)
    # the resampled first linear layer sees a 3x3 feature map as the old one saw its 2x2 area
    # average: f_old = A f A^T per channel, with A the 2x3 area weights
    a = torch.tensor([[2 / 3, 1 / 3, 0.0], [0.0, 1 / 3, 2 / 3]])
    f = torch.randn(5, 48, 3, 3)
    f_old = torch.einsum("ai,ncij,bj->ncab", a, f, a)
    lin_old, lin_new = src.mlp[1], bigger.mlp[1]
    assert torch.allclose(lin_new(f.flatten(1)), lin_old(f_old.flatten(1)), atol=1e-5)


def test_depth_ambiguity_ceiling_is_one_at_the_true_depth_and_falls_off():
    from sdfcore.learn.ambiguity import depth_ratio, scaled_iou
    from sdfcore.learn.decode import dataset_look
    from sdfcore.scene import Scene, Shape
    cone = prims.BY_NAME["cone"].index
    gt = dataset_look(Scene(shapes=[Shape.of(cone, position=(0.0, 2.0, 0.0), rotation=(30.0, 0.0, 0.0))]))
    assert scaled_iou(gt, 1.0) == pytest.approx(1.0)
    near, far = scaled_iou(gt, 1.02), scaled_iou(gt, 1.1)
    assert 0.5 < near < 0.99 and far < near
    cam = np.asarray(gt.camera.position, float)
    s = gt.shapes[0]
    scaled = Scene(shapes=[s.copy(position=tuple(cam + 1.1 * (np.asarray(s.position) - cam)),
                                  dims=tuple(d * (1.0 if k < 2 else 1.1) for k, d in enumerate(s.dims)))],
                   camera=gt.camera)
    assert depth_ratio(scaled, gt) == pytest.approx(1.1, rel=1e-6)   # slopes (a, b) do not scale
