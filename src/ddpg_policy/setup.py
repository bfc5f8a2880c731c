from pathlib import Path

from setuptools import find_packages, setup

package_name = "ddpg_policy"
# the shipped policies (the checkout's models/ folder): share/ddpg_policy/models/<traffic>/{actor.pt,metadata.json}
# (relative paths: colcon takes data_files relative to this folder)
_models = sorted(p for p in Path("../../models").glob("*") if (p / "actor.pt").is_file())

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
