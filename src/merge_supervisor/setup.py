from setuptools import find_packages, setup

package_name = "merge_supervisor"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/merge_supervisor.param.yaml']),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description='Algorithm 1: the ST planner supervising the RL policy, and its node.',
    license="Apache-2.0",
    entry_points={"console_scripts": ['merge_supervisor_node = merge_supervisor.node:main']},
)
