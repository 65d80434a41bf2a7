"""The bus's rule for one publisher, on stand-ins for rclpy's objects: through the bus while
the middleware matches no reader the bus does not know; through the middleware for good once
it does, the first message behind what the bus still holds."""
from trms_common.node_bus import (AHEAD, IN_ORDER, RECOUNT, LocalBus, LocalPublisher,
                                  destroy_subscription)


class FakePublisher:
    def __init__(self, log):
        self.topic_name, self.matched, self.log = '/t', 0, log

    def get_subscription_count(self):
        return self.matched

    def publish(self, data):
        self.log.append(('dds', data))


class Sub:
    raw, msg_type = True, None

    def __init__(self, log, name):
        self.topic_name = '/t'
        self.callback = lambda data: log.append((name, data))


class FakeNode:
    def __init__(self, log):
        self.log, self.subscriptions = log, []

    def create_publisher(self, msg_type, topic, qos):
        self.pub = FakePublisher(self.log)
        return self.pub


def setup():
    log = []
    node = FakeNode(log)
    pub = LocalPublisher(node, None, '/t', None)
    node.subscriptions = [Sub(log, 'a'), Sub(log, 'b')]
    bus = LocalBus([node])
    pub.bus = bus
    return log, node, pub, bus


def test_readers_of_the_process_get_it_through_the_bus_in_order():
    log, node, pub, bus = setup()
    node.pub.matched = 2
    for k in range(3):
        pub.publish(k)
    assert log == []                                # queued until drained
    assert bus.drain() == 3
    assert log == [('a', 0), ('b', 0), ('a', 1), ('b', 1), ('a', 2), ('b', 2)]


def test_a_reader_the_bus_does_not_know_sends_the_topic_through_the_middleware_in_turn():
    log, node, pub, bus = setup()
    node.pub.matched = 2
    pub.publish(0)
    node.pub.matched = 3                            # a reader in another process
    for k in range(1, RECOUNT + 3):
        pub.publish(k)
    bus.drain()
    switched = RECOUNT                              # the next look at the count
    bus_part = [x for x in log if x[0] != 'dds']
    assert bus_part == [(n, k) for k in range(switched) for n in 'ab']
    # the first message through the middleware came after the bus had delivered the rest
    assert log[len(bus_part):] == [('dds', k) for k in range(switched, RECOUNT + 3)]
    node.pub.matched = 2                            # it left: the middleware stays
    pub.publish(99)
    assert log[-1] == ('dds', 99) and pub.via_dds


def test_a_new_reader_of_the_process_is_served_from_the_next_look():
    log, node, pub, bus = setup()
    node.pub.matched = 2
    pub.publish(0)
    node.subscriptions.append(Sub(log, 'c'))
    node.pub.matched = 3
    for k in range(1, RECOUNT + 1):
        pub.publish(k)
    bus.drain()
    assert ('c', RECOUNT) in log and not pub.via_dds
    assert [x for x in log if x[0] == 'dds'] == []


def test_a_publisher_without_a_spinner_uses_the_middleware():
    log = []
    node = FakeNode(log)
    pub = LocalPublisher(node, None, '/t', None)
    pub.publish(1)
    assert log == [('dds', 1)]


def test_a_topic_without_readers_in_the_process_goes_through_the_middleware_until_one_comes():
    log = []
    node = FakeNode(log)
    pub = LocalPublisher(node, None, '/t', None)
    pub.bus = LocalBus([node])
    pub.publish(0)                                  # nobody matched yet
    assert log == [('dds', 0)] and not pub.via_dds
    node.subscriptions = [Sub(log, 'a')]
    node.pub.matched = 1
    for k in range(1, RECOUNT + 2):
        pub.publish(k)
    pub.bus.drain()
    # the next look at the count, RECOUNT messages after the first, finds the reader
    assert log[1:RECOUNT] == [('dds', k) for k in range(1, RECOUNT)]
    assert log[RECOUNT:] == [('a', RECOUNT), ('a', RECOUNT + 1)]


def test_an_answer_published_at_once_reaches_its_readers_ahead_of_the_queue():
    """The controller's command (``at_once``): handed to the readers inside ``publish``, while
    what was queued before waits its turn; once a reader outside is matched, through the
    middleware behind the queue like any topic."""
    log, node, pub, bus = setup()
    node.pub.matched = 2
    pub.publish('queued')
    answer = LocalPublisher(node, None, '/t', None, at_once=AHEAD)
    middleware = node.pub                           # the answer's own
    middleware.matched = 2
    answer.bus = bus
    answer.publish('now')
    assert log == [('a', 'now'), ('b', 'now')]
    bus.drain()
    assert log[2:] == [('a', 'queued'), ('b', 'queued')]
    middleware.matched = 3                          # a reader in another process
    answer.countdown = 0                            # its next look at the count
    pub.publish('behind')
    answer.publish('later')
    assert log[4:] == [] and answer.via_dds
    bus.drain()
    assert log[4:] == [('a', 'behind'), ('b', 'behind'), ('dds', 'later')]


def test_a_reader_of_the_process_that_goes_is_not_taken_for_one_outside(monkeypatch):
    """A subscription its node destroys (the reference's first measurement) leaves the bus at
    once, while the middleware may match it a moment longer: the topic stays on the bus. A
    reader the bus does not know, once that moment is over, still switches it."""
    log, node, pub, bus = setup()
    node.pub.matched = 2
    pub.publish(0)
    bus.drain()
    node.subscriptions = node.subscriptions[1:]     # 'a' destroyed ...
    bus.rescan()                                    # ... and the bus told (or another look)
    for k in range(1, 2 * RECOUNT):                 # the middleware still matches it
        pub.publish(k)
    bus.drain()
    assert not pub.via_dds
    assert log == [('a', 0), ('b', 0)] + [('b', k) for k in range(1, 2 * RECOUNT)]
    bus.left = {}                                   # the grace over, the count still 2
    pub.countdown = 0
    pub.publish('outside')
    bus.drain()
    assert pub.via_dds and log[-1] == ('dds', 'outside')


def test_a_node_that_destroys_a_subscription_tells_the_bus():
    log, node, pub, bus = setup()
    node.pub.matched = 2
    node.destroy_subscription = lambda sub: node.subscriptions.remove(sub)
    gone = node.subscriptions[0]
    generation = bus.generation
    destroy_subscription(node, gone)
    assert bus.generation == generation + 1 and bus.leaving('/t', 0) == 1
    pub.publish(1)
    bus.drain()
    assert log == [('b', 1)] and not pub.via_dds


def test_a_sample_published_in_order_follows_what_the_bus_held_and_queues_inside_a_delivery():
    """A sample (``IN_ORDER``): what was queued before it is delivered first (the reference
    its reader needs), then the sample inside ``publish``; published from inside a delivery,
    it goes in turn."""
    log, node, pub, bus = setup()
    node.pub.matched = 2
    pub.publish('reference')
    sample = LocalPublisher(node, None, '/t', None, at_once=IN_ORDER)
    sample.bus = bus
    node.pub.matched = 2
    sample.publish('sample 0')
    assert log == [('a', 'reference'), ('b', 'reference'), ('a', 'sample 0'), ('b', 'sample 0')]
    assert not bus.queue
    # 'a' answers 'first' with a sample: inside the delivery, behind 'second'
    node.subscriptions[0].callback = lambda data: (log.append(('a', data)),
                                                   data == 'first' and sample.publish('nested'))
    bus.rescan()
    del log[:]
    pub.publish('first')
    pub.publish('second')
    bus.drain()
    assert log == [('a', 'first'), ('b', 'first'), ('a', 'second'), ('b', 'second')]
    bus.drain()
    assert log[4:] == [('a', 'nested'), ('b', 'nested')]
