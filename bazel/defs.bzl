"""Bazel rules for texforge: one rule per step, each a deterministic action.

Every rule runs `texforge STEP SRC -o OUT OPTIONS...` on declared inputs
only (the source, `data` for the files a scene names, the texforge binary),
so the actions are hermetic and byte-identical on any machine and thread
count: what Bazel's disk cache, remote cache and remote execution need.

    local_repository(name = "texforge_rules", path = "third_party/texforge/bazel")
    load("@texforge_rules//:defs.bzl", "texforge_local")
    texforge_local(name = "texforge", path = "/usr/local/bin/texforge")   # a built texforge

    load("@texforge_rules//:defs.bzl", "texforge_mip", "texforge_env")
    texforge_mip(name = "albedo", src = "albedo.png", out = "albedo.ktx2", options = ["--filter=kaiser"])
    texforge_env(name = "sky", src = "sky.exr", out = "sky_{face}.exr", options = ["--to=faces"])

`out` is the `-o` argument: `{face}` in it stands for the six files
px nx py ny pz nz, `{level}` for `levels` files 0 .. levels - 1; every file
is declared. `options` are the step's flags as on the command line.
"""

_FACES = ["px", "nx", "py", "ny", "pz", "nz"]

def _expand(out, levels):
    names = [out]
    if "{face}" in out:
        names = [n.replace("{face}", f) for n in names for f in _FACES]
    if "{level}" in out:
        if levels < 1:
            fail("out has {level}: set levels to the number of files")
        names = [n.replace("{level}", str(l)) for n in names for l in range(levels)]
    return names

def _step_impl(ctx):
    step = ctx.attr._step
    outs = [ctx.actions.declare_file(n) for n in _expand(ctx.attr.out, ctx.attr.levels)]
    pattern = "/".join([p for p in [ctx.bin_dir.path, ctx.label.workspace_root, ctx.label.package, ctx.attr.out] if p])
    args = ctx.actions.args()
    args.add("--quiet")
    args.add(step)
    args.add(ctx.file.src)
    args.add("-o", pattern)
    inputs = [ctx.file.src] + ctx.files.data
    scene = getattr(ctx.file, "scene", None)
    if scene:
        args.add("--scene=" + scene.path)
        inputs.append(scene)
    args.add_all(ctx.attr.options)
    ctx.actions.run(
        executable = ctx.executable.texforge,
        arguments = [args],
        inputs = inputs,
        outputs = outs,
        mnemonic = "Texforge",
        progress_message = "texforge %s %s" % (step, ctx.label),
    )
    return [DefaultInfo(files = depset(outs))]

def _attrs(step, scene):
    attrs = {
        "_step": attr.string(default = step),
        "src": attr.label(mandatory = True, allow_single_file = True, doc = "The input: a texture, or a scene (.toml)."),
        "out": attr.string(mandatory = True, doc = "The output file name, or a pattern with {face} / {level}."),
        "levels": attr.int(default = 0, doc = "With {level} in out: how many level files."),
        "options": attr.string_list(doc = "The step's flags, as on the command line (--size=512)."),
        "data": attr.label_list(allow_files = True, doc = "Other files the job reads: a scene's meshes, textures, sky map."),
        "texforge": attr.label(
            default = "@texforge//:texforge",
            executable = True,
            cfg = "exec",
            allow_single_file = True,
            doc = "The texforge binary (texforge_local makes @texforge//:texforge).",
        ),
    }
    if scene:
        attrs["scene"] = attr.label(allow_single_file = True, doc = "preview: the scene a light map (src) is shown in.")
    return attrs

def _rule(step, scene = False):
    return rule(
        implementation = _step_impl,
        attrs = _attrs(step, scene),
        doc = "`texforge %s`: see texforge's README." % step,
    )

texforge_convert = _rule("convert")
texforge_mip = _rule("mip")
texforge_normal = _rule("normal")
texforge_env = _rule("env")
texforge_lightmap = _rule("lightmap")
texforge_preview = _rule("preview", scene = True)

def _local_impl(rctx):
    rctx.symlink(rctx.attr.path, "texforge")
    rctx.file("BUILD.bazel", 'exports_files(["texforge"])\n')

texforge_local = repository_rule(
    implementation = _local_impl,
    attrs = {"path": attr.string(mandatory = True, doc = "The absolute path of a built texforge binary.")},
    local = True,
    doc = "A repository `@NAME//:texforge` holding a texforge binary built outside Bazel (cargo build --release).",
)
