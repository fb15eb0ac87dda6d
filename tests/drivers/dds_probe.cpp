// dds_probe DOMAIN TOPIC COUNT TIMEOUT_MS: reads up to COUNT sensor_msgs/JointState samples from
// the DDS topic TOPIC (best effort, as ROS 2's sensor-data profile) in DOMAIN, prints one line
// "q1 q2 q3" per sample on stdout, exits 0 when COUNT arrived, 1 when TIMEOUT_MS passed first.
// The Cyclone DDS configuration comes from CYCLONEDDS_URI (the test gives the bridge's).
#include <dds/dds.h>

#include "sensor_msgs.h"

#include <cstdio>
#include <cstdlib>

int main(int argc, char **argv)
{
    if (argc != 5) {
        std::fprintf(stderr, "usage: dds_probe DOMAIN TOPIC COUNT TIMEOUT_MS\n");
        return 2;
    }
    const auto domain = static_cast<dds_domainid_t>(std::atoi(argv[1]));
    const int count = std::atoi(argv[3]);
    const dds_time_t deadline = dds_time() + DDS_MSECS(std::atoi(argv[4]));
    const dds_entity_t participant = dds_create_participant(domain, nullptr, nullptr);
    if (participant < 0) {
        std::fprintf(stderr, "dds_probe: no participant: %s\n", dds_strretcode(participant));
        return 2;
    }
    const dds_entity_t topic = dds_create_topic(participant, &sensor_msgs_msg_dds__JointState__desc, argv[2], nullptr, nullptr);
    dds_qos_t *qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 5);
    const dds_entity_t reader = dds_create_reader(participant, topic, qos, nullptr);
    dds_delete_qos(qos);
    const dds_entity_t waitset = dds_create_waitset(participant);
    dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS);
    dds_waitset_attach(waitset, reader, reader);
    int got = 0;
    while (got < count && dds_time() < deadline) {
        dds_waitset_wait_until(waitset, nullptr, 0, deadline);
        void *samples[8] = {};
        dds_sample_info_t infos[8];
        const int n = dds_take(reader, samples, infos, 8, 8);
        for (int i = 0; i < n && got < count; ++i) {
            if (!infos[i].valid_data)
                continue;
            const auto *m = static_cast<const sensor_msgs_msg_dds__JointState_ *>(samples[i]);
            if (m->position._length != 3)
                continue;
            std::printf("%.9f %.9f %.9f\n", m->position._buffer[0], m->position._buffer[1], m->position._buffer[2]);
            ++got;
        }
        if (n > 0)
            dds_return_loan(reader, samples, n);
    }
    std::fflush(stdout);
    dds_delete(participant);
    return got == count ? 0 : 1;
}
