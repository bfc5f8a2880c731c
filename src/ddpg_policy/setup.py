from setuptools import find_packages, setup

package_name = "ddpg_policy"
setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["network/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="DDPG merge policy: training, deployable artefacts and the policy node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ['ddpg_policy_node = ddpg_policy.node:main']},
)
