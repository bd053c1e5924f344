<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profiles of the air hockey services, for one host (shared memory plus UDP loopback and
  LAN). Services load this file by default (override with AIRHOCKEY_DDS_PROFILES or
  --dds-profiles). Every data writer and reader is created from one of the four QoS classes:

    sensor_stream  best effort, volatile, keep last     joint states, frames, detections, estimates
    command        reliable, volatile, writer keeps 32  actions, velocity commands, PA10 commands
    latched_state  reliable, transient local, last 1    heartbeats, statuses a late joiner needs
    event          reliable, volatile, keep all         episode control, summaries, reset requests

  Profile names: <class>.writer and <class>.reader; the participant is "airhockey.participant".
  Data sharing (zero-copy) is off: a killed process leaves its data-sharing segments in /dev/shm
  with nothing to tell whose they are; the shared-memory transport carries local traffic.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Camera frames (900 KiB at 640x480 BGR) must fit a shared-memory segment. -->
      <transport_descriptor>
        <transport_id>airhockey_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
      <!-- UDP on one host. 4 MiB socket buffers (the kernel's default, 212992 bytes, holds about 90
           small datagrams: a service not scheduled for ~0.1 s while the 1 kHz joint states arrive
           loses what follows, reliable samples and their repairs included, and a 900 KiB camera
           frame never fits). Linux caps them at net.core.rmem_max / wmem_max:
           deploy/sysctl/60-airhockey-dds.conf raises those (docs/deployment.md, "Socket buffers"). -->
      <transport_descriptor>
        <transport_id>airhockey_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <!-- The lab network (docs/deployment.md): UDP on the lab's interfaces only. The allow-list
           names every lab host's address; a host keeps the one it has, so one list serves all
           hosts, and loopback and every other interface are left out. Camera frames are 900 KiB:
           larger socket buffers, so that a frame's 15 fragments are not dropped. Add a host's
           address here when you add a host. -->
      <transport_descriptor>
        <transport_id>airhockey_lab_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>16</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>10.217.0.1</address>  <!-- robot PC -->
          <address>10.217.0.2</address>  <!-- vision PC -->
          <address>10.217.0.3</address>  <!-- learner PC -->
          <address>10.217.0.4</address>  <!-- operator console -->
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="airhockey.participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>airhockey_shm</transport_id>
          <transport_id>airhockey_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <!-- A crashed service is dropped from discovery after 10 s. -->
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- The default participant with Fast DDS's statistics topics (_fastdds_statistics_*: latencies,
         throughput, RTPS traffic, losses, discovery; read them with eProsima's Fast DDS
         Monitor or any reader of their types): the option dds-participant airhockey.participant.statistics
         on every service. The same without a profile: FASTDDS_STATISTICS=<the list below> in the
         services' environment (docs/monitoring.md). -->
    <participant profile_name="airhockey.participant.statistics">
      <rtps>
        <userTransports>
          <transport_id>airhockey_shm</transport_id>
          <transport_id>airhockey_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property>
              <name>fastdds.statistics</name>
              <value>HISTORY_LATENCY_TOPIC;NETWORK_LATENCY_TOPIC;PUBLICATION_THROUGHPUT_TOPIC;SUBSCRIPTION_THROUGHPUT_TOPIC;RTPS_SENT_TOPIC;RTPS_LOST_TOPIC;HEARTBEAT_COUNT_TOPIC;ACKNACK_COUNT_TOPIC;NACKFRAG_COUNT_TOPIC;GAP_COUNT_TOPIC;DATA_COUNT_TOPIC;RESENT_DATAS_TOPIC;SAMPLE_DATAS_TOPIC;PDP_PACKETS_TOPIC;EDP_PACKETS_TOPIC;DISCOVERY_TOPIC;PHYSICAL_DATA_TOPIC</value>
            </property>
          </properties>
        </propertiesPolicy>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- UDP only (loopback and LAN), for the services that exchange no large samples (all but the
         simulator and the vision: camera frames). A service SIGKILLed and restarted at once takes
         its predecessor's participant id, and with it the shared-memory port files the dead process
         left behind; Fast DDS 2.9 was seen to reopen such a port in a state where nothing it
         received reached the new participant (a restarted reset sequencer stayed undiscovered for
         10 minutes). Without the shared-memory transport a restart is a fresh UDP socket. -->
    <participant profile_name="airhockey.participant.udp">
      <rtps>
        <userTransports>
          <transport_id>airhockey_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- DDS Security (docs/deployment.md, "DDS Security"): the two participants above with Fast
         DDS's builtin plugins: PKI-DH authentication, Access-Permissions, AES-GCM-GMAC. The files
         (CAs, governance, this process's certificate, key and permissions) are not named here: a
         participant takes them from the lab's security folder (deploy/security/make-pki.sh;
         AIRHOCKEY_DDS_SECURITY_DIR or dds-security DIR) for its identity (its program's, or
         dds-identity NAME; common/dds/include/dds/access.hpp). A secured participant sees only
         secured participants of the same PKI. -->
    <participant profile_name="airhockey.participant.secure">
      <rtps>
        <userTransports>
          <transport_id>airhockey_shm</transport_id>
          <transport_id>airhockey_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <participant profile_name="airhockey.participant.udp.secure">
      <rtps>
        <userTransports>
          <transport_id>airhockey_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Several hosts, SIMPLE discovery without multicast: UDP on the lab interfaces only
         (airhockey_lab_udp), no multicast locator at all (metatraffic and user data unicast), and
         the participant announcements sent to the lab hosts listed as initial peers (16
         participant ids per host). No server needed, but every host must be listed here. -->
    <participant profile_name="airhockey.participant.lan">
      <rtps>
        <userTransports>
          <transport_id>airhockey_lab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
          <!-- A unicast metatraffic locator without address: Fast DDS fills in the allowed
               interfaces; with it, no multicast metatraffic locator is created. -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4/></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>10.217.0.1</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.2</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.3</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.4</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Several hosts, discovery through the lab's discovery servers (the normal lab set-up,
         configs/launch/lab.yaml): a CLIENT of the primary server on the robot PC and of the backup
         on the learner PC (both `fastdds discovery`, managed by the launcher). Clients talk to no
         one but the servers for discovery (no multicast, no announcements to peers), then send
         user data directly to each other, unicast UDP on the lab interfaces only. Either server
         alone suffices; a client keeps pinging a lost one and reconnects when it returns. -->
    <participant profile_name="airhockey.participant.lab">
      <rtps>
        <userTransports>
          <transport_id>airhockey_lab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>10.217.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
              <RemoteServer prefix="44.53.01.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>10.217.0.3</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <!-- How often a client pings a server it has not (or no longer) connected to. -->
            <clientAnnouncementPeriod><sec>0</sec><nanosec>500000000</nanosec></clientAnnouncementPeriod>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
          <!-- Without it Fast DDS 2.9 also opens the SIMPLE multicast locator (239.255.0.1) for a
               client; a unicast metatraffic locator of our own leaves multicast out. -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4/></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>

    <!-- The lab profile's secured twin (`airhockey launch configs/launch/lab.yaml --dds-security DIR`
         takes it): the lab transport and DDS Security, and discovery without servers: SIMPLE
         over unicast to the lab hosts, as airhockey.participant.lan. Fast DDS 2.9.1's discovery
         server cannot be secured: a secured `fastdds discovery` aborts on its first client
         (SecurityManager::encode_rtps_message, assertion `receiving_list.size() > 0`), and with
         RTPS protection off it fails every secured EDP endpoint (docs/deployment.md, "The secured
         lab"). So a secured lab runs no server (lab.yaml's servers say when_secured: skip). -->
    <participant profile_name="airhockey.participant.lab.secure">
      <rtps>
        <userTransports>
          <transport_id>airhockey_lab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4/></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>10.217.0.1</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.2</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.3</address></udpv4></locator>
            <locator><udpv4><address>10.217.0.4</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- The lab's discovery servers (run by the launcher: `fastdds discovery -x PROFILE@FILE`).
         The GUID prefixes are the ones `fastdds discovery -i 0` / `-i 1` would take. UDP on the
         lab interface only (no shared memory, so a killed server leaves nothing in /dev/shm).
         Each server is also a client of the other, so that they share what they know. -->
    <participant profile_name="airhockey.discovery.primary">
      <rtps>
        <prefix>44.53.00.5f.45.50.52.4f.53.49.4d.41</prefix>
        <userTransports>
          <transport_id>airhockey_lab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.01.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>10.217.0.3</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <clientAnnouncementPeriod><sec>0</sec><nanosec>500000000</nanosec></clientAnnouncementPeriod>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>10.217.0.1</address><port>11811</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
    <participant profile_name="airhockey.discovery.backup">
      <rtps>
        <prefix>44.53.01.5f.45.50.52.4f.53.49.4d.41</prefix>
        <userTransports>
          <transport_id>airhockey_lab_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>10.217.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <clientAnnouncementPeriod><sec>0</sec><nanosec>500000000</nanosec></clientAnnouncementPeriod>
            <leaseDuration><sec>10</sec></leaseDuration>
            <leaseAnnouncement><sec>2</sec></leaseAnnouncement>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>10.217.0.3</address><port>11811</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>

    <!-- sensor_stream: the newest sample matters, a lost one is replaced by the next. -->
    <data_writer profile_name="sensor_stream.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="sensor_stream.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- command: none may be lost silently; a full history blocks the writer for at most 50 ms. -->
    <data_writer profile_name="command.writer">
      <topic>
        <!-- The last 32 (0.64 s at 50 Hz), not all: a reader that falls behind (a loaded tool,
             the campaign's client) must never hold the writer back. Kept all, one slow reader
             blocked the safety service's write() and made the writer announce ever longer
             HEARTBEAT/GAP ranges to every reader at 100 Hz; the lock-step loop froze under load
             and stayed frozen (docs/measurements/2026-12-25-stall-stress/). A reader that
             loses commands sees it in header.seq. -->
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>2000</max_samples>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>50000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="command.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>2000</max_samples>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- latched_state: a reader that joins late gets the last sample of every instance. -->
    <data_writer profile_name="latched_state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- A reader keeps every instance it has seen (Fast DDS 2.9 never forgets one, and refuses
         the samples of a new one when max_instances is reached; the default is 10): heartbeats
         are keyed by service name, so 64 is the number of distinct service names a domain may
         have (and one sample each, as the history keeps). A refused sample is counted as rejected
         (airhockey status, REJECTED). -->
    <data_reader profile_name="latched_state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_instances>64</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- event: every sample is delivered in order; a reader that was not there misses it. -->
    <data_writer profile_name="event.writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>1000</max_samples>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>200000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="event.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>1000</max_samples>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
