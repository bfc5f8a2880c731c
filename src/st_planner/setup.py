from setuptools import find_packages, setup

package_name = "st_planner"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/st_planner.param.yaml']),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description='S-T lattice DP + OSQP speed planner (the MPC) and its node.',
    license="Apache-2.0",
    entry_points={"console_scripts": ['st_planner_node = st_planner.node:main']},
)
