from setuptools import find_packages, setup

package_name = "gap_planner"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ['config/gap_planner.param.yaml']),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description='A second speed planner (IDM-style gap follower) behind the planner contract, and the gap-seeking controller node.',
    license="Apache-2.0",
    entry_points={"console_scripts": ['gap_planner_node = gap_planner.node:main', 'gap_seeking_node = gap_planner.gap_seeking_node:main']},
)
