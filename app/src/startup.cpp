#include "startup.h"

namespace sc::app {

std::variant<drivers::Config, QString> resolveConfig(const ConsoleOptions &options)
{
    drivers::Config config;
    if (options.configPath.isEmpty()) {
        config = drivers::ConfigStore::defaults();
    } else {
        auto loaded = drivers::ConfigStore::load(options.configPath);
        if (auto *err = std::get_if<drivers::ConfigError>(&loaded))
            return QStringLiteral("configuration %1 refused: %2").arg(options.configPath, err->message());
        config = std::get<drivers::Config>(loaded);
    }
    if (options.plc)
        config.plc.endpoint = *options.plc;
    if (options.pico)
        config.pico.endpoint = *options.pico;
    if (options.dds)
        config.dds.enabled = true;
    if (options.ddsDomain)
        config.dds.domainId = *options.ddsDomain;
    if (!options.camera.isEmpty())
        config.camera.source = options.camera;
    else if (options.simulate)
        config.camera.source = QStringLiteral("synthetic");
    return config;
}

} // namespace sc::app
