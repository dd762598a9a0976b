# Copyright 2026 phri_controller developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""config/sros2_policy.xml matches the topic contract: every topic, one publisher of torques."""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

from phri_controller.description import topics

POLICY = Path(__file__).resolve().parents[2] / 'config' / 'sros2_policy.xml'


def policy_name(name: str, namespace: str, node: str) -> str:
    """Return the fully qualified name of a policy entry (``~x`` is the node's own ``x``)."""
    name = '~/' + name[1:] if name.startswith('~') else name
    return topics.resolve(name, namespace, node)


def grants() -> dict[str, dict[str, set[str]]]:
    """Return {enclave: {'publish'|'subscribe'|'reply'|'request': {'/name', ...}}}."""
    out: dict[str, dict[str, set[str]]] = {}
    for enclave in ET.parse(POLICY).getroot().iter('enclave'):
        rights = out.setdefault(enclave.get('path', ''), {})
        for profile in enclave.iter('profile'):
            ns, node = profile.get('ns', '/'), profile.get('node', '')
            for group in profile:
                for right in ('publish', 'subscribe', 'reply', 'request'):
                    if group.get(right) == 'ALLOW':
                        names = {policy_name(e.text.strip(), ns, node) for e in group if e.text}
                        rights.setdefault(right, set()).update(names)
    return out


def resolved(name: str) -> str:
    """Return a contract name as it resolves without a namespace (the policy's profiles)."""
    return topics.resolve(name)


def contract_topics() -> set[str]:
    return {
        resolved(v)
        for k, v in vars(topics).items()
        if k.isupper() and isinstance(v, str) and not k.endswith('_NODE')
    }


def test_every_topic_and_service_of_the_contract_is_granted_to_someone():
    g = grants()
    granted = set().union(*(names for rights in g.values() for names in rights.values()))
    missing = contract_topics() - granted
    assert not missing, f'not in config/sros2_policy.xml: {sorted(missing)}'


def test_only_the_controller_may_publish_torques_and_the_sim_takes_them():
    g = grants()
    effort = resolved(topics.EFFORT_COMMANDS)
    publishers = [e for e, rights in g.items() if effort in rights.get('publish', ())]
    assert publishers == ['/phri/controller']
    assert effort in g['/phri/sim_bridge']['subscribe']


def test_user_commands_come_from_the_user_enclave_and_the_services_are_served_once():
    g = grants()
    for topic in (resolved(topics.DESIRED_FORCE), resolved(topics.DESIRED_VELOCITY)):
        assert [e for e, r in g.items() if topic in r.get('publish', ())] == ['/phri/user']
        assert topic in g['/phri/controller']['subscribe']
    for service, server in (
        (resolved(topics.ENGAGE), '/phri/controller'),
        (resolved(topics.ZERO_FT), '/phri/controller'),
        (resolved(topics.SIM_RESET), '/phri/sim_bridge'),
    ):
        assert [e for e, r in g.items() if service in r.get('reply', ())] == [server]
        assert service in g['/phri/user']['request']
