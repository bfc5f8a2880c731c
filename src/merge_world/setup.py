from setuptools import find_packages, setup

package_name = "merge_world"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["config/vehicle_model.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The merge stack's shared world model: snapshots and route, ego kinematics and limits, the "
                "prediction model f-hat, the config loader, the ROS helpers, topic names and the planner node base.",
    license="Apache-2.0",
)
