from pathlib import Path

from setuptools import find_packages, setup

package_name = "ddpg_policy"
# the shipped policies (models/<traffic>/, with their training records): the deployable files go to
# share/ddpg_policy/models/<traffic>/{actor.pt,metadata.json} (paths relative to this folder, as colcon takes them)
_models = sorted(p for p in Path("models").glob("*") if (p / "actor.pt").is_file())
if not _models:
    raise SystemExit("ddpg_policy: no shipped model under models/*/actor.pt (the node's default model_dir needs one)")

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/ddpg_policy.param.yaml']),
    ] + [("share/" + package_name + "/models/" + m.name, [str(m / "actor.pt"), str(m / "metadata.json")])
         for m in _models],
    install_requires=["setuptools"],
    zip_safe=True,
    description='The DDPG merge policy: the deployable torch artefact, the shipped models and the policy node.',
    license="Apache-2.0",
    entry_points={"console_scripts": ['ddpg_policy_node = ddpg_policy.node:main']},
)
