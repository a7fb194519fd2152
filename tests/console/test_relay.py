"""The console node's plain cores: service calls and the E-STOP join, the set-point relay, the live frames
(duck-typed clients and futures, no rclpy)."""
import threading
from types import SimpleNamespace

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, ParameterValue

from kite_control.console.commands import Command
from kite_control.console.health import HealthBook
from kite_control.console.live import LiveState
from kite_control.console.services import EstopJoin, call, call_simple, mode_outcome, success_outcome
from kite_control.console.setpoints import ParamClients, SetpointRelay

DBL = ParameterType.PARAMETER_DOUBLE


class Done:
    """A future that has already completed (or failed)."""

    def __init__(self, value=None, error=None):
        self.value, self.error = value, error

    def result(self):
        if self.error:
            raise self.error
        return self.value

    def add_done_callback(self, cb):
        cb(self)


class Client:
    """A service client answering each request with answer(request)."""

    def __init__(self, answer=None, ready=True):
        self.answer, self.ready, self.requests = answer, ready, []

    def service_is_ready(self):
        return self.ready

    def call_async(self, request):
        self.requests.append(request)
        try:
            return Done(self.answer(request))
        except Exception as exc:  # the call itself failed
            return Done(error=exc)


def test_call_reports_missing_result_and_failure():
    seen = []
    call(Client(ready=False), 'req', seen.append, lambda: seen.append('missing'))
    call(Client(lambda r: 'answer'), 'req', seen.append, lambda: seen.append('missing'))
    call(Client(lambda r: 1 / 0), 'req', seen.append, lambda: seen.append('missing'))
    assert seen[:2] == ['missing', 'answer'] and isinstance(seen[2], ZeroDivisionError)


def test_call_simple_reads_the_answer_or_says_why_not():
    out = []
    ok = SimpleNamespace(success=True, message='re-armed')
    call_simple(Client(lambda r: ok), 'req', '/winch_driver/estop', out.append, success_outcome)
    call_simple(Client(ready=False), 'req', '/winch_driver/estop', out.append, success_outcome)
    call_simple(Client(lambda r: 1 / 0), 'req', '/winch_driver/estop', out.append, success_outcome)
    assert (out[0].accepted, out[0].message) == (True, 're-armed')
    assert (out[1].accepted, out[1].message) == (False, '/winch_driver/estop not available')
    assert not out[2].accepted and out[2].message.startswith('failed: ZeroDivisionError')
    mode = mode_outcome(SimpleNamespace(accepted=False, reason='no link', mode=0))
    assert (mode.accepted, mode.message, mode.extra) == (False, 'no link', {'mode': 0})


def test_estop_join_answers_once_both_parts_are_in():
    out = []
    join = EstopJoin(out.append)
    join.driver(SimpleNamespace(success=True, message='neutral', fault_flags=0x10))
    assert out == []
    join.missing('controller', '/controller/set_mode')()
    assert len(out) == 1 and out[0].accepted and out[0].extra == {'driver_ok': True}
    assert out[0].message == 'driver: neutral (faults 0x10); controller: /controller/set_mode not available'
    out.clear()
    join = EstopJoin(out.append)
    join.controller(SimpleNamespace(accepted=True, reason=''))
    join.driver(RuntimeError('gone'))
    assert out[0].accepted and out[0].extra == {'driver_ok': False}
    assert out[0].message == "driver: failed: RuntimeError('gone'); controller: STOP"


def _controller(values):
    """Parameter-service clients of a controller with these double parameters (name -> value)."""
    def describe(req):
        return SimpleNamespace(descriptors=[ParameterDescriptor(
            name=n, type=DBL, floating_point_range=[FloatingPointRange(from_value=0.0, to_value=29.0)])
            for n in req.names])

    def set_(req):
        p = req.parameters[0]
        values[p.name] = p.value.double_value
        return SimpleNamespace(results=[SimpleNamespace(successful=True, reason='')])
    return ParamClients(
        Client(lambda req: SimpleNamespace(result=SimpleNamespace(names=list(values)))), Client(describe),
        Client(lambda req: SimpleNamespace(values=[ParameterValue(type=DBL, double_value=values[n])
                                                   for n in req.names])), Client(set_))


def test_setpoints_discovered_refreshed_set_and_forgotten():
    values = {'deploy_current_a': 15.0, 'gain': 2.0}
    clients = _controller(values)
    logged = []
    relay = SetpointRelay(clients, '/controller', r'^deploy_current_', threading.Lock(), log=logged.append)
    relay.tick()
    assert list(relay.params) == ['deploy_current_a'] and relay.version == 1
    assert logged == ['set-points from /controller: deploy_current_a']
    assert [p['name'] for p in relay.due(0.0)] == ['deploy_current_a'] and relay.due(0.5) is None
    values['deploy_current_a'] = 16.0
    relay.tick()
    assert relay.params['deploy_current_a'].value == 16.0 and relay.version == 2
    assert relay.due(0.6) is not None
    out = []
    relay.set_param(Command('set_param', args={'name': 'deploy_current_a', 'value': 40}), out.append)
    relay.set_param(Command('set_param', args={'name': 'gain', 'value': 1}), out.append)
    relay.set_param(Command('set_param', args={'name': 'deploy_current_a', 'value': '12.5'}), out.append)
    assert not out[0].accepted and 'out of range' in out[0].message
    assert (out[1].accepted, out[1].message) == (False, "/controller has no set-point 'gain'")
    assert (out[2].accepted, out[2].message, out[2].extra) == (True, 'deploy_current_a = 12.5 A', {'value': 12.5})
    assert values['deploy_current_a'] == 12.5 and relay.version == 3
    clients.get.ready = False
    relay.tick()
    relay.tick()
    assert relay.params
    relay.tick()
    assert relay.params == {} and relay.version == 4


def test_live_frame_carries_data_health_recorder_and_params_when_due():
    live = LiveState(HealthBook())
    relay = SetpointRelay(_controller({'deploy_current_a': 15.0}), '/controller', '', live.lock)
    relay.tick()
    live.note_winch({'battery_voltage_v': 24.0}, 10.0)
    live.note_winch({'battery_voltage_v': 23.9}, 10.1)
    live.note_diag([{'name': 'recorder', 'level': 'ok', 'message': 'recording 3 topics into bags/x',
                     'values': {'bag': 'bags/x'}}], 10.1)
    live.set_graph(['recorder'])
    live.note_command({'t': 1.0, 'command': 'estop'})
    flags = {'replay': False, 'commands_enabled': True, 'estop_live': True, 'estop_enabled': True}
    f = live.frame(10.2, relay, flags, record_service=True)
    assert f['winch'] == {'battery_voltage_v': 23.9} and f['winch_seq'] == 2 and f['ages']['/winch/state'] == 0.1
    assert f['recorder']['up'] and f['recorder']['recording'] and f['recorder']['bag'] == 'bags/x'
    assert f['params'][0]['name'] == 'deploy_current_a' and f['params_version'] == 1 and f['estop_live']
    assert 'params' not in live.frame(10.3, relay, flags, record_service=True)
    hello = live.hello('/console', relay, flags)
    assert hello['controller_node'] == '/controller' and hello['recent'] == [{'t': 1.0, 'command': 'estop'}]


def test_a_failed_discovery_is_tried_again_at_the_next_tick():
    values = {'deploy_current_a': 15.0}
    clients = _controller(values)
    answers = clients.list.answer
    clients.list.answer = lambda req: 1 / 0
    relay = SetpointRelay(clients, '/controller', '', threading.Lock())
    relay.tick()
    assert relay.params == {} and relay.version == 0
    clients.list.answer = answers
    relay.tick()
    assert list(relay.params) == ['deploy_current_a'] and relay.version == 1
